"""The user's sketch: mask polygons and directed strokes, its file, and its rasterization.

A :class:`Sketch` lives in **pixel** space (see ``frame.py``): ``(u, v)`` with
the origin at the top-left corner of the image, ``v`` down, over an image of
``image_size = (W, H)`` pixels that spans the box's x-y face. Strokes run
root to tip. The file is ``sketch.json`` version 1::

    {"format": "hairsketch.sketch", "version": 1, "image_size": [W, H],
     "view": {"yaw": 0, "pitch": 0, "roll": 0},
     "mask": [polygon, ...], "strokes": [polyline, ...]}

Rasterization (:meth:`Sketch.rasterize`) gives the network input: the mask as
the union of the polygons' loops (a lasso that crosses itself or overshoots
its start is cut into its simple loops at the crossings, and every loop is
filled, so no part of what it encloses is lost; see :func:`polygon_loops`)
and the sparse sketch map holding the unit stroke tangent in the image plane's
world axes (x right, y up) at every pixel a stroke passes through.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hairsketch.core.frame import IMAGE_SIZE, View, pixel_to_world_dirs
from hairsketch.fileio import atomic_write
from hairsketch.limits import brief

__all__ = [
    "FORMAT",
    "VERSION",
    "MAX_POINTS",
    "MAX_IMAGE_SIDE",
    "COORD_LIMIT",
    "Sketch",
    "SketchError",
    "fill_polygons",
    "polygon_loops",
    "draw_strokes",
    "mask_to_polygons",
]

FORMAT = "hairsketch.sketch"
VERSION = 1
#: Most points (mask vertices plus stroke vertices) a sketch may hold.
MAX_POINTS = 100_000
#: Largest image side a sketch may declare, in pixels.
MAX_IMAGE_SIDE = 16384
#: Coordinates must satisfy ``|u| <= COORD_LIMIT * W`` and ``|v| <= COORD_LIMIT * H``.
COORD_LIMIT = 4.0
#: Largest step between stroke samples when drawing, in pixels.
STROKE_STEP = 0.5

_KEYS = {"format", "version", "image_size", "view", "mask", "strokes"}


class SketchError(ValueError):
    """A sketch (file, JSON text or arrays) is malformed; the message says where and how.

    ``path``: the sketch file, when the sketch came from one (else None).
    """

    def __init__(self, message: str, path=None):
        super().__init__(message)
        self.path = None if path is None else str(path)


@dataclass(frozen=True, eq=False)
class Sketch:
    """Mask polygons plus root-to-tip strokes drawn in a view, in pixel coordinates.

    image_size : (W, H) positive ints, the image the coordinates refer to
    view : the view the sketch was drawn in
    mask : tuple of (k, 2) float64 polygons, k >= 3 (closed implicitly)
    strokes : tuple of (m, 2) float64 polylines, m >= 2, root to tip

    Arrays are converted to read-only float64 on construction; use
    :meth:`equals` to compare (``==`` is identity).
    """

    image_size: tuple[int, int]
    view: View = field(default_factory=View)
    mask: tuple[np.ndarray, ...] = ()
    strokes: tuple[np.ndarray, ...] = ()

    def __post_init__(self):
        size = _check_size(self.image_size, "Sketch")
        if not isinstance(self.view, View):
            raise SketchError(f"Sketch: view must be a View, got {type(self.view).__name__}")
        mask = _as_arrays(self.mask, "mask", "Sketch")
        strokes = _as_arrays(self.strokes, "strokes", "Sketch")
        _check_arrays(mask, strokes, size, "Sketch")
        object.__setattr__(self, "image_size", size)
        object.__setattr__(self, "mask", mask)
        object.__setattr__(self, "strokes", strokes)

    # -- files -------------------------------------------------------------
    @classmethod
    def load(cls, path: str | os.PathLike) -> Sketch:
        """Read a sketch.json file; raises :class:`SketchError` naming the file and problem."""
        from hairsketch.limits import read_input

        path = Path(path)

        def error(p, problem):
            if problem == "no such file":
                problem = "cannot read the sketch file (no such file)"
            return SketchError(f"{p}: {problem}", path=p)

        raw = read_input(path, error, "sketch", key="sketch_bytes")
        from hairsketch.limits import sniff

        found = sniff(raw[:16])
        if found:
            raise error(path, f"not a sketch file (not JSON text: it is {found or 'binary data'})")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise SketchError(f"{path}: not a sketch file (not UTF-8 text)", path=path) from None
        try:
            return cls.from_json(text, source=str(path))
        except SketchError as e:
            e.path = str(path)
            raise

    def save(self, path: str | os.PathLike) -> None:
        """Write sketch.json atomically (a temporary file in the same folder, then ``os.replace``)."""
        atomic_write(path, self.to_json().encode("utf-8"))

    def to_dict(self) -> dict:
        """The JSON-ready mapping of sketch.json v1 (floats round-trip exactly)."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "image_size": [int(self.image_size[0]), int(self.image_size[1])],
            "view": self.view.to_dict(),
            "mask": [p.tolist() for p in self.mask],
            "strokes": [s.tolist() for s in self.strokes],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str, source: str = "sketch JSON") -> Sketch:
        """Parse sketch.json text; ``source`` names the origin in error messages."""
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as e:
            raise SketchError(f"{source}: not a sketch file (not valid JSON: {e})") from None
        return cls.from_dict(data, source)

    @classmethod
    def from_dict(cls, data, source: str = "sketch") -> Sketch:
        """Check and convert a decoded sketch.json mapping."""
        if not isinstance(data, dict):
            raise SketchError(f"{source}: not a sketch file (top level is not a JSON object)")
        if not isinstance(data.get("format"), str) or data.get("format") != FORMAT:
            raise SketchError(
                f"{source}: not a sketch file (format is {brief(data.get('format'))}, expected {FORMAT!r})"
            )
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise SketchError(f"{source}: unsupported sketch version {brief(version)} (expected {VERSION})")
        if version > VERSION:
            raise SketchError(
                f"{source}: sketch version {version} was written by a newer hairsketch "
                f"(this one reads version {VERSION}); please upgrade hairsketch"
            )
        if version != VERSION:
            raise SketchError(f"{source}: unsupported sketch version {version} (expected {VERSION})")
        missing, extra = _KEYS - set(data), set(data) - _KEYS
        if missing:
            raise SketchError(f"{source}: missing keys {sorted(missing)}")
        if extra:
            raise SketchError(f"{source}: unknown keys {sorted(extra)}")
        size = _check_size(data["image_size"], source)
        try:
            view = View.from_dict(data["view"])
        except ValueError as e:
            raise SketchError(f"{source}: view: {e}") from None
        mask = _parse_lists(data["mask"], "mask", source)
        strokes = _parse_lists(data["strokes"], "strokes", source)
        _check_arrays(mask, strokes, size, source)
        return cls(size, view, mask, strokes)

    # -- derived -------------------------------------------------------------
    def equals(self, other: Sketch) -> bool:
        """Exact equality of size, view and every coordinate."""
        return (
            self.image_size == other.image_size
            and self.view == other.view
            and len(self.mask) == len(other.mask)
            and len(self.strokes) == len(other.strokes)
            and all(np.array_equal(a, b) for a, b in zip(self.mask, other.mask, strict=True))
            and all(np.array_equal(a, b) for a, b in zip(self.strokes, other.strokes, strict=True))
        )

    def scaled_to(self, size: int | tuple[int, int]) -> Sketch:
        """The same sketch in an image of ``size`` (side, or ``(W, H)``) covering the same extent.

        Coordinates scale by ``(W' / W, H' / H)``: the app draws on e.g. 512 px,
        the networks read 128 px.
        """
        new = _check_size((size, size) if isinstance(size, (int, np.integer)) else size, "scaled_to")
        s = np.array([new[0] / self.image_size[0], new[1] / self.image_size[1]])
        if np.all(s == 1.0):
            return self
        return Sketch(new, self.view, tuple(p * s for p in self.mask), tuple(p * s for p in self.strokes))

    def with_strokes(self, strokes) -> Sketch:
        return Sketch(self.image_size, self.view, self.mask, tuple(strokes))

    def rasterize(self, size: int = IMAGE_SIZE) -> tuple[np.ndarray, np.ndarray]:
        """The network input at ``size`` x ``size`` pixels.

        returns : sketch_map (2, size, size) float32, unit world (x, y-up) stroke
            tangents on the stroke pixels, 0 elsewhere; mask (size, size) bool
        """
        s = self.scaled_to(size)
        shape = (size, size)
        return draw_strokes(s.strokes, shape), fill_polygons(s.mask, shape)


# -- rasterization kernels ---------------------------------------------------
MAX_LOOP_POINTS = 1024
"""Polygons with more points than this are filled by the nonzero rule, not split into loops."""


def fill_polygons(polygons, shape: tuple[int, int]) -> np.ndarray:
    """Union of the simple loops of the polygons (:func:`polygon_loops`), filled at pixel centres.

    polygons : sequence of (k, 2) float pixel (u, v) polygons, closed implicitly
    shape : (H, W)
    returns : (H, W) bool

    A self-crossing or overshooting lasso keeps every region any of its loops
    encloses (never the even-odd rule's holes where it winds twice). A polygon
    of more than ``MAX_LOOP_POINTS`` points (no hand-drawn lasso; the loop walk
    is quadratic in its points) is filled by the nonzero winding rule instead,
    which agrees with the loops' union except where loops of opposite turns
    overlap. Each
    simple loop is a scanline fill: each edge crosses the rows whose centre
    ``v = r + 0.5`` lies in ``[v_min, v_max)`` (half open, so a shared vertex
    counts once); a pixel is inside when an odd number of crossings lie to the
    right of its centre.
    """
    H, W = int(shape[0]), int(shape[1])
    out = np.zeros((H, W), dtype=bool)
    polys = [np.asarray(poly, dtype=np.float64).reshape(-1, 2) for poly in polygons]
    simple = _simple_flags(polys)
    loops = []
    for poly, ok in zip(polys, simple, strict=True):
        if len(poly) > MAX_LOOP_POINTS:  # the loop walk is quadratic: the nonzero rule instead
            _fill_simple(poly, out, nonzero=True)
        elif len(poly) >= 3:
            loops += [poly] if ok else polygon_loops(poly)
    # every simple loop turned the same way: its winding is 1 inside and 0 outside, so one nonzero
    # fill of all their edges is the union of their fills (in one pass, not one per loop)
    loops = [q if _signed_area(q) >= 0 else q[::-1] for q in loops]
    if loops:
        a = np.concatenate(loops)
        b = np.concatenate([np.roll(q, -1, axis=0) for q in loops])
        _fill_edges(a, b, out, nonzero=True)
    return out


def _signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _simple_flags(polys: list[np.ndarray], most: int = 16) -> list[bool]:
    """:func:`_is_simple` of each polygon; those of up to ``most`` points in one test per size
    (a mask painted as many small polygons: one Python call each cost most of a rasterization)."""
    flags = [False] * len(polys)
    by_size: dict[int, list[int]] = {}
    for n, p in enumerate(polys):
        k = len(p)
        if 3 <= k <= most:
            by_size.setdefault(k, []).append(n)
        elif 3 < k <= MAX_LOOP_POINTS:
            flags[n] = _is_simple(p)
        else:
            flags[n] = k == 3
    for k, idx in by_size.items():
        ok = np.ones(len(idx), bool) if k == 3 else _simple_many(np.stack([polys[n] for n in idx]))
        for n, f in zip(idx, ok, strict=True):
            flags[n] = bool(f)
    return flags


def _simple_many(p: np.ndarray) -> np.ndarray:
    """(m,) bool of closed polygons (m, k, 2): no two non-adjacent edges meet and no vertex repeats."""
    k = p.shape[1]
    r = np.round(p, 9)
    same = np.all(r[:, :, None] == r[:, None], axis=-1)  # (m, k, k)
    same[:, np.arange(k), np.arange(k)] = False
    a, b = p, np.roll(p, -1, axis=1)
    i, j = np.triu_indices(k, 2)
    keep = ~((i == 0) & (j == k - 1))  # the first and the last edge share a vertex
    i, j = i[keep], j[keep]
    return ~same.any(axis=(1, 2)) & ~_segments_cross(a[:, i], b[:, i], a[:, j], b[:, j]).any(axis=1)


def polygon_loops(polygon) -> list[np.ndarray]:
    """The simple loops of a closed polygon, cut at its self-crossings and revisited vertices.

    polygon : (k, 2) float, closed implicitly
    returns : list of (m, 2) float64 loops, m >= 3 (the polygon itself when it is simple)

    Walking the polygon, each edge is tested against the path so far; where it
    crosses an earlier edge (or returns to an earlier vertex), the part of the
    path since that crossing is a closed loop: it is split off, and the walk
    goes on from the crossing point. What is left at the end is the last loop.
    """
    p = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if len(p) < 3:
        return []
    if len(p) == 3 or _is_simple(p):
        return [p]
    loops: list[np.ndarray] = []
    path = [p[0]]
    for q in list(p[1:]) + [p[0]]:
        while True:
            a = path[-1]
            hit = _first_crossing(np.asarray(path), a, q)
            if hit is None:
                break
            i, x = hit  # the new edge crosses path edge (i, i + 1) at x
            loop = np.asarray([x] + path[i + 1 :])
            if len(loop) >= 3:
                loops.append(loop)
            path = path[: i + 1] + [x]
        same = [i for i, v in enumerate(path[:-1]) if np.all(np.abs(v - q) < 1e-9)]
        if same:  # back at an earlier vertex: the path since then is a loop
            i = same[0]
            loop = np.asarray(path[i:])
            if len(loop) >= 3:
                loops.append(loop)
            path = path[: i + 1]
        elif np.any(np.abs(path[-1] - q) > 1e-12):
            path.append(q)
    if len(path) >= 3:
        loops.append(np.asarray(path))
    return loops


def _is_simple(p: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed polygon (k, 2) meet and no vertex repeats."""
    return bool(_simple_many(np.asarray(p, np.float64)[None])[0])


def _segments_cross(a, b, c, d, eps: float = 1e-12) -> np.ndarray:
    """(n,) bool: segment a-b and segment c-d meet (touching counts), all (n, 2)."""

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    proper = (o1 * o2 < -eps) & (o3 * o4 < -eps)
    return (
        proper
        | ((np.abs(o1) <= eps) & _on(a, b, c))
        | ((np.abs(o2) <= eps) & _on(a, b, d))
        | ((np.abs(o3) <= eps) & _on(c, d, a))
        | ((np.abs(o4) <= eps) & _on(c, d, b))
    )


def _on(p, q, r) -> np.ndarray:
    """r lies in the bounding box of p-q (for collinear points: on the segment)."""
    return (
        (np.minimum(p[..., 0], q[..., 0]) <= r[..., 0])
        & (r[..., 0] <= np.maximum(p[..., 0], q[..., 0]))
        & (np.minimum(p[..., 1], q[..., 1]) <= r[..., 1])
        & (r[..., 1] <= np.maximum(p[..., 1], q[..., 1]))
    )


def _first_crossing(path: np.ndarray, a: np.ndarray, q: np.ndarray):
    """Where segment a-q first properly crosses an edge of the open path (n, 2), ending at a.

    returns : (edge index i, crossing point (2,)) nearest a, or None; the last edge
        (which ends at a) is not tested
    """
    if len(path) < 3:
        return None
    c, d = path[:-2], path[1:-1]
    r, s = q - a, d - c
    den = r[0] * s[:, 1] - r[1] * s[:, 0]
    ok = np.abs(den) > 1e-12
    den = np.where(ok, den, 1.0)
    w = c - a
    t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / den  # along a-q
    u = (w[:, 0] * r[1] - w[:, 1] * r[0]) / den  # along c-d
    hit = ok & (t > 1e-9) & (t <= 1.0 + 1e-12) & (u >= 0.0) & (u < 1.0)
    if not hit.any():
        return None
    i = int(np.flatnonzero(hit)[np.argmin(t[hit])])
    return i, a + min(t[i], 1.0) * r


def _fill_simple(p: np.ndarray, out: np.ndarray, nonzero: bool = False) -> None:
    """Or the scanline fill of one polygon (k, 2) into ``out`` (H, W) bool: even-odd, or with
    ``nonzero`` the nonzero winding rule (crossings counted with the edge's direction)."""
    if len(p) >= 3:
        _fill_edges(p, np.roll(p, -1, axis=0), out, nonzero)


def _fill_edges(a: np.ndarray, b: np.ndarray, out: np.ndarray, nonzero: bool = False) -> None:
    """Or the scanline fill of the closed edge set a[i] -> b[i] ((E, 2) each) into ``out``."""
    H, W = out.shape
    if len(a):
        ylo, yhi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
        r0 = np.clip(np.ceil(ylo - 0.5), 0, H).astype(np.int64)
        r1 = np.clip(np.ceil(yhi - 0.5), 0, H).astype(np.int64)  # exclusive
        n = np.maximum(r1 - r0, 0)
        if n.sum() == 0:
            return
        hist = np.zeros(H * (W + 1), dtype=np.int64)
        for lo, hi in _batches(n):  # bounded temporaries whatever the polygon's size
            ne = n[lo:hi]
            e = lo + np.repeat(np.arange(hi - lo), ne)
            row = r0[e] + (np.arange(ne.sum()) - np.repeat(np.cumsum(ne) - ne, ne))
            yc = row + 0.5
            t = (yc - a[e, 1]) / (b[e, 1] - a[e, 1])  # rows only exist where the edge is not horizontal
            xi = a[e, 0] + t * (b[e, 0] - a[e, 0])
            left = np.clip(np.ceil(xi - 0.5), 0, W).astype(np.int64)  # centres strictly left of xi
            w = np.where(b[e, 1] > a[e, 1], 1, -1) if nonzero else None
            hist += np.bincount(row * (W + 1) + left, w, minlength=H * (W + 1)).astype(np.int64)
        hist = hist.reshape(H, W + 1)
        right_of = np.cumsum(hist[:, ::-1], axis=1)[:, ::-1]  # crossings at index >= j
        out |= (right_of[:, 1:] != 0) if nonzero else (right_of[:, 1:] & 1).astype(bool)


def draw_strokes(strokes, shape: tuple[int, int]) -> np.ndarray:
    """Sparse sketch map: unit stroke tangents on the pixels the strokes pass through.

    strokes : sequence of (m, 2) float pixel polylines, root to tip
    shape : (H, W)
    returns : (2, H, W) float32, world (x right, y up) tangent; 0 off the strokes

    Each segment is sampled at steps of at most 0.5 px, exactly one pixel per
    sample (no anti-aliasing). Where samples share a pixel the later one wins:
    a later stroke over an earlier one, and within a stroke a later segment.
    Zero-length segments draw nothing.
    """
    H, W = int(shape[0]), int(shape[1])
    out = np.zeros((2, H, W), dtype=np.float32)
    segs = [np.stack([s[:-1], s[1:]], axis=1) for s in (np.asarray(x, np.float64) for x in strokes)]
    segs = [s for s in segs if len(s)]
    if not segs:
        return out
    seg = np.concatenate(segs)  # (n, 2 ends, 2), in drawing order
    d = seg[:, 1] - seg[:, 0]
    length = np.linalg.norm(d, axis=1)
    keep = length > 0
    seg, d, length = seg[keep], d[keep], length[keep]
    t0, t1 = _clip_segments(seg[:, 0], d, W, H)
    vis = t1 > t0
    seg, d, length, t0, t1 = seg[vis], d[vis], length[vis], t0[vis], t1[vis]
    if len(seg) == 0:
        return out
    k = np.maximum(np.ceil((t1 - t0) * length / STROKE_STEP).astype(np.int64), 1) + 1
    tang = pixel_to_world_dirs(d / length[:, None])
    for lo, hi in _batches(k):  # in drawing order, so a later batch wins as a later sample does
        kb = k[lo:hi]
        i = lo + np.repeat(np.arange(hi - lo), kb)
        j = np.arange(kb.sum()) - np.repeat(np.cumsum(kb) - kb, kb)
        t = t0[i] + (t1 - t0)[i] * (j / (k - 1)[i])
        q = seg[i, 0] + t[:, None] * d[i]
        c = np.floor(q[:, 0]).astype(np.int64)
        r = np.floor(q[:, 1]).astype(np.int64)
        ok = (c >= 0) & (c < W) & (r >= 0) & (r < H)
        lin, src = (r * W + c)[ok], i[ok]
        _, first_rev = np.unique(lin[::-1], return_index=True)
        last = len(lin) - 1 - first_rev  # the last sample on each pixel
        out[0].reshape(-1)[lin[last]] = tang[src[last], 0]
        out[1].reshape(-1)[lin[last]] = tang[src[last], 1]
    return out


def _batches(counts: np.ndarray, budget: int = 1 << 18):
    """Consecutive ranges ``[lo, hi)`` of ``counts`` (K,) each summing to about ``budget`` or less
    (a single larger count makes its own range): bounded temporaries for the kernels."""
    ends = np.cumsum(counts)
    lo = 0
    while lo < len(counts):
        base = ends[lo - 1] if lo else 0
        hi = max(int(np.searchsorted(ends, base + budget, side="right")), lo + 1)
        yield lo, hi
        lo = hi


def mask_to_polygons(mask: np.ndarray) -> tuple[np.ndarray, ...]:
    """An exact polygon cover of a binary mask: one rectangle per horizontal run of pixels.

    mask : (H, W) bool
    returns : tuple of (4, 2) float64 rectangles; :func:`fill_polygons` of them
        at the same shape reproduces ``mask`` exactly
    """
    m = np.asarray(mask, dtype=bool)
    padded = np.pad(m, ((0, 0), (1, 1)))
    dm = np.diff(padded.astype(np.int8), axis=1)
    rs, cs = np.nonzero(dm == 1)
    re, ce = np.nonzero(dm == -1)  # row-major order pairs starts with ends
    rs, cs, ce = rs.astype(np.float64), cs.astype(np.float64), ce.astype(np.float64)
    rects = np.stack(
        [np.stack([cs, rs], 1), np.stack([ce, rs], 1), np.stack([ce, rs + 1], 1), np.stack([cs, rs + 1], 1)],
        axis=1,
    )
    return tuple(rects)


def _clip_segments(p0: np.ndarray, d: np.ndarray, W: int, H: int) -> tuple[np.ndarray, np.ndarray]:
    """Liang-Barsky: parameter range ``[t0, t1]`` of ``p0 + t d`` inside ``[0, W] x [0, H]``."""
    t0, t1 = np.zeros(len(p0)), np.ones(len(p0))
    for axis, hi in ((0, W), (1, H)):
        x, dx = p0[:, axis], d[:, axis]
        moving = dx != 0
        safe = np.where(moving, dx, 1.0)
        ta, tb = (0.0 - x) / safe, (hi - x) / safe
        lo, up = np.minimum(ta, tb), np.maximum(ta, tb)
        t0 = np.where(moving, np.maximum(t0, lo), t0)
        t1 = np.where(moving, np.minimum(t1, up), t1)
        outside = ~moving & ((x < 0) | (x > hi))
        t1 = np.where(outside, -1.0, t1)
    return t0, t1


# -- validation -----------------------------------------------------------------
def _check_size(size, source: str) -> tuple[int, int]:
    ok = isinstance(size, (list, tuple)) and len(size) == 2
    ok = ok and all(isinstance(x, (int, np.integer)) and not isinstance(x, bool) for x in size)
    if not ok or not all(0 < int(x) <= MAX_IMAGE_SIDE for x in size):
        raise SketchError(
            f"{source}: image_size must be two positive integers [W, H] "
            f"(at most {MAX_IMAGE_SIDE}), got {brief(size)}"
        )
    return (int(size[0]), int(size[1]))


def _parse_lists(items, key: str, source: str) -> tuple[np.ndarray, ...]:
    """Check the JSON structure of ``mask`` or ``strokes`` point by point, then convert."""
    what = "polygon" if key == "mask" else "stroke"
    if not isinstance(items, list):
        raise SketchError(f"{source}: {key} must be a list of {what}s, got {type(items).__name__}")
    total = 0
    for i, poly in enumerate(items):
        if not isinstance(poly, list):
            raise SketchError(f"{source}: {key}[{i}] must be a list of [x, y] points")
        total += len(poly)
    if total > MAX_POINTS:
        raise SketchError(f"{source}: {key} has {total} points, more than the limit of {MAX_POINTS}")
    out = []
    for i, poly in enumerate(items):
        for j, pt in enumerate(poly):
            if not (
                isinstance(pt, list)
                and len(pt) == 2
                and all(type(x) in (int, float) and math.isfinite(x) for x in pt)
            ):
                raise SketchError(f"{source}: {key}[{i}][{j}] is not two finite numbers [x, y]: {brief(pt)}")
        out.append(np.array(poly, dtype=np.float64).reshape(-1, 2))
    return tuple(out)


def _as_arrays(items, key: str, source: str) -> tuple[np.ndarray, ...]:
    if isinstance(items, np.ndarray) or not isinstance(items, (list, tuple)):
        raise SketchError(f"{source}: {key} must be a sequence of (n, 2) arrays")
    out = []
    for i, a in enumerate(items):
        try:
            a = np.array(a, dtype=np.float64)
        except (TypeError, ValueError):
            raise SketchError(f"{source}: {key}[{i}] is not an array of numbers") from None
        if a.ndim != 2 or a.shape[1] != 2:
            raise SketchError(f"{source}: {key}[{i}] must have shape (n, 2), got {a.shape}")
        a.flags.writeable = False
        out.append(a)
    return tuple(out)


def _check_arrays(mask, strokes, size: tuple[int, int], source: str) -> None:
    total = sum(len(p) for p in mask) + sum(len(s) for s in strokes)
    if total > MAX_POINTS:
        raise SketchError(f"{source}: {total} points in all, more than the limit of {MAX_POINTS}")
    lim = COORD_LIMIT * np.array(size, dtype=np.float64)
    for key, items, need in (("mask", mask, 3), ("strokes", strokes, 2)):
        what = "a mask polygon" if key == "mask" else "a stroke"
        for i, a in enumerate(items):
            if len(a) < need:
                raise SketchError(f"{source}: {key}[{i}] has {len(a)} point(s); {what} needs at least {need}")
            bad = ~np.all(np.isfinite(a), axis=1)
            if bad.any():
                j = int(np.argmax(bad))
                raise SketchError(f"{source}: {key}[{i}][{j}] is not two finite numbers: {a[j].tolist()}")
            far = np.any(np.abs(a) > lim, axis=1)
            if far.any():
                j = int(np.argmax(far))
                raise SketchError(
                    f"{source}: {key}[{i}][{j}] = {a[j].tolist()} lies absurdly far outside the "
                    f"{size[0]} x {size[1]} image (limit {COORD_LIMIT:g} x the image size)"
                )
