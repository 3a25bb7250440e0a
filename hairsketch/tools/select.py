"""Wisp selection: on the scalp, or by a strand sketch, and how selections combine.

**On the scalp** (:func:`select_on_scalp`): the user paints or lassos a region
of the image; a strand is selected when its root falls in a region pixel and
the root is on the side of the head facing the camera: the bust's outward
normal there (``Bust.sdf_gradient``) turned into the view points toward the
camera (+z), and the root is not hidden by the bust (its depth is within
``SCALP_DEPTH`` of the bust's z-buffer at its pixel, plus the surface's slope
times two z-buffer pixels, as a grazing surface moves that much across one).

**By a strand sketch** (:func:`select_by_stroke`): the stroke and every
projected strand are resampled to ``N_SAMPLES`` points at equal arc length;
the shape distance of a strand is its discrete Frechet distance to the stroke,
divided by the stroke's length, plus ``CURVATURE_WEIGHT`` times the mean
absolute difference of the turning angles at the samples (the vertex
curvatures the paper compares). Strands under ``threshold`` match; the
selection then grows to the strands whose roots lie within ``grow`` (world
units; default ``GROW_ROOTS`` times the root spacing ``sqrt(scalp area / S)``) of a match and
whose distance is under ``GROW_SLACK * threshold``, so that it is a wisp and
not scattered strands, nor hair that goes another way.

Selections are (S,) bool over the current strands; :func:`combine_selection`
adds, subtracts, inverts and clears.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from hairsketch.core.frame import FULL, View
from hairsketch.core.strands import Strands
from hairsketch.tools.cut import check_polyline
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import check_image_size, mask_lookup, project_points

__all__ = [
    "MODES",
    "N_SAMPLES",
    "THRESHOLD",
    "select_on_scalp",
    "select_by_stroke",
    "shape_distance",
    "combine_selection",
    "paint_mask",
]

MODES = ("replace", "add", "subtract", "invert", "clear")
#: Points per resampled polyline for the shape distance.
N_SAMPLES = 16
#: Default match threshold of the shape distance (Frechet / stroke length + curvature term).
THRESHOLD = 0.12
#: Weight of the mean turning-angle difference (radians) in the shape distance.
CURVATURE_WEIGHT = 0.25
#: Grow to roots within this many root spacings (sqrt(scalp area / S)) of a match.
GROW_ROOTS = 2.0
#: Grown strands may be this many times the threshold from the stroke.
GROW_SLACK = 2.0
#: A root deeper than this below the bust's z-buffer at its pixel is hidden (world units, 2 cells).
SCALP_DEPTH = 2 * FULL.cell


def _no_hair(strands, tool="select"):
    if strands is None or len(strands) == 0:
        raise ToolError(f"{tool}: there is no hair yet; build from a sketch first")


def select_on_scalp(strands: Strands, region, view: View) -> np.ndarray:
    """(S,) bool: strands whose root lies in ``region`` and faces the camera.

    region : (H, W) bool painted pixels of ``view``'s image of ``(W, H)`` pixels
    """
    from hairsketch.core.bust import Bust

    _no_hair(strands)
    region = np.asarray(region, dtype=bool)
    if region.ndim != 2 or region.size == 0:
        raise ToolError(f"select: the region must be a 2D image (H, W), got shape {region.shape}")
    h, w = region.shape
    roots = strands.roots.astype(np.float64)
    xy, depth = project_points(roots, view, (w, h))
    inside = mask_lookup(region, xy)
    sel = np.zeros(len(strands), dtype=bool)
    idx = np.flatnonzero(inside)
    if idx.size:
        bust = Bust.default()
        n = view.apply_dirs(bust.sdf_gradient(roots[idx]))
        facing = n[:, 2] > 0
        bz = bust.front_z(view, 256)
        c = np.clip(np.floor(xy[idx] * (256.0 / np.array([w, h]))).astype(np.int64), 0, 255)
        # the z-buffer samples pixel centres: a surface at a grazing angle moves by its slope there
        slope = np.hypot(n[:, 0], n[:, 1]) / np.maximum(n[:, 2], 1e-3)
        tol = SCALP_DEPTH + 2.0 * (FULL.cell * 128 / 256) * slope
        seen = depth[idx] >= bz[c[:, 1], c[:, 0]] - tol
        sel[idx] = facing & seen
    return sel


def paint_mask(paths, radius: float, image_size) -> np.ndarray:
    """(H, W) bool: pixels whose centre is within ``radius`` of a brush path (each (K, 2), K >= 1)."""
    w, h = check_image_size(image_size, "select")
    if not (isinstance(radius, (int, float)) and np.isfinite(radius) and radius > 0):
        raise ToolError(f"select: the brush radius must be a positive number of pixels, got {radius!r}")
    seeds = np.zeros((h, w), dtype=bool)
    for path in paths:
        p = check_polyline(path, "select", "brush path", min_points=1)
        if len(p) > 1:
            p = _densify(p, 0.5)
        c = np.floor(p).astype(np.int64)
        ok = (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)
        seeds[c[ok, 1], c[ok, 0]] = True
    if not seeds.any():
        return seeds
    return ndimage.distance_transform_edt(~seeds) <= radius


def _densify(poly: np.ndarray, step: float) -> np.ndarray:
    from hairsketch.tools.cut import _densify as densify

    return densify(poly, step)


def _resample_2d(xy: np.ndarray, offsets: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Projected polylines resampled to ``n`` points: (S, n, 2) and their 2D lengths (S,)."""
    pts = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
    s = Strands(pts - pts.mean(axis=0), offsets)  # centred: float32 keeps ~1e-4 px
    r = s.resampled(n)
    return r.points[:, :2].astype(np.float64).reshape(-1, n, 2) + pts.mean(axis=0)[:2], s.lengths


def _turning(p: np.ndarray) -> np.ndarray:
    """(..., n - 2) signed turning angles of polylines (..., n, 2)."""
    d = np.diff(p, axis=-2)
    ang = np.arctan2(d[..., 1], d[..., 0])
    return (np.diff(ang, axis=-1) + np.pi) % (2 * np.pi) - np.pi


def _frechet(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(S,) discrete Frechet distance of polylines a (S, n, 2) to one polyline b (m, 2)."""
    d = np.linalg.norm(a.transpose(1, 0, 2)[:, None, :, :] - b[None, :, None, :], axis=-1)  # (n, m, S)
    n, m = d.shape[:2]
    ca = np.empty_like(d)
    ca[0, 0] = d[0, 0]
    for i in range(1, n):
        ca[i, 0] = np.maximum(ca[i - 1, 0], d[i, 0])
    for j in range(1, m):
        ca[0, j] = np.maximum(ca[0, j - 1], d[0, j])
    for i in range(1, n):
        prev, row, di = ca[i - 1], ca[i], d[i]
        for j in range(1, m):
            best = np.minimum(np.minimum(prev[j], prev[j - 1]), row[j - 1])
            np.maximum(best, di[j], out=row[j])
    return ca[-1, -1]


class _Shapes:
    """The projected hair and the resampled stroke, for distances of any subset of strands."""

    def __init__(self, strands: Strands, stroke, view: View, image_size):
        size = check_image_size(image_size, "select")
        stroke = check_polyline(stroke, "select")
        b, length = _resample_2d(stroke, np.array([0, len(stroke)]), N_SAMPLES)
        if length[0] <= 0:
            raise ToolError("select: the stroke has no length")
        self.strands, self.view, self.size = strands, view, size
        self.b, self.length = b[0], float(length[0])
        o = strands.offsets
        ends = strands.points[np.concatenate([o[:-1], o[1:] - 1])]
        ends = project_points(ends, view, size, with_depth=False)[0]
        # the Frechet distance is at least the distance of the first points, and of the last points
        first = np.linalg.norm(ends[: len(strands)] - self.b[0], axis=1)
        last = np.linalg.norm(ends[len(strands) :] - self.b[-1], axis=1)
        self.bound = np.maximum(first, last) / self.length

    def distance(self, idx: np.ndarray) -> np.ndarray:
        """(len(idx),) shape distances of the strands ``idx``."""
        st = self.strands
        if idx.size == 0:
            return np.zeros(0)
        counts = st.counts[idx]
        offsets = np.concatenate([[0], np.cumsum(counts)])
        rows = np.repeat(st.offsets[idx] - offsets[:-1], counts) + np.arange(offsets[-1])
        xy = project_points(st.points[rows], self.view, self.size, with_depth=False)[0]
        a, _ = _resample_2d(xy, offsets, N_SAMPLES)
        fr = _frechet(a, self.b) / self.length
        curv = np.abs(_turning(a) - _turning(self.b)[None]).mean(axis=1)
        return fr + CURVATURE_WEIGHT * curv


def shape_distance(strands: Strands, stroke, view: View, image_size, limit: float | None = None):
    """(S,) float64 shape distance of each projected strand to the stroke (see the module doc).

    limit : strands provably farther than this (by their end points alone) get ``inf``
    """
    shapes = _Shapes(strands, stroke, view, image_size)
    out = np.full(len(strands), np.inf)
    idx = np.flatnonzero(shapes.bound <= (np.inf if limit is None else limit))
    out[idx] = shapes.distance(idx)
    return out


def select_by_stroke(
    strands: Strands,
    stroke,
    view: View,
    image_size,
    *,
    threshold: float | None = None,
    grow: float | None = None,
) -> np.ndarray:
    """(S,) bool: the strands whose projected shape matches the stroke, grown to a wisp.

    stroke : (K, 2) pixels, root to tip, in ``view``'s image of ``image_size``
    threshold : the shape distance a match may have (default ``THRESHOLD``)
    grow : root radius of the growth, world units (default ``GROW_ROOTS`` root spacings; 0: none)
    """
    _no_hair(strands)
    threshold = THRESHOLD if threshold is None else threshold
    if not (isinstance(threshold, (int, float)) and np.isfinite(threshold) and threshold > 0):
        raise ToolError(f"select: the threshold must be a positive number, got {threshold!r}")
    if grow is not None and not (isinstance(grow, (int, float)) and np.isfinite(grow) and grow >= 0):
        raise ToolError(f"select: grow must be a radius >= 0 in world units, got {grow!r}")
    shapes = _Shapes(strands, stroke, view, image_size)
    dist = np.full(len(strands), np.inf)
    first = np.flatnonzero(shapes.bound <= threshold)
    dist[first] = shapes.distance(first)
    match = dist <= threshold
    if not match.any():
        near = np.min(dist, initial=np.inf)
        near_txt = f"the nearest shape is {near:.2f} away" if np.isfinite(near) else "no strand ends near it"
        raise ToolError(
            f"select: the stroke matches no strand ({near_txt}, threshold {threshold:g}); "
            "draw it root to tip along a strand"
        )
    roots = strands.roots.astype(np.float64)
    if grow is None:
        grow = _root_spacing(strands) * GROW_ROOTS
    if grow > 0:
        near = cKDTree(roots[match]).query(roots, distance_upper_bound=grow)[0] <= grow
        more = np.flatnonzero(near & ~np.isfinite(dist) & (shapes.bound <= GROW_SLACK * threshold))
        dist[more] = shapes.distance(more)
        match |= near & (dist <= GROW_SLACK * threshold)
    return match


def _root_spacing(strands: Strands) -> float:
    """The typical distance between neighbouring roots: ``sqrt(scalp area / S)`` (world units)."""
    from hairsketch.core.bust import Bust

    return float(np.sqrt(Bust.default().scalp_area() / max(len(strands), 1)))


def combine_selection(old, new, mode: str = "replace") -> np.ndarray:
    """(S,) bool: ``new`` combined into ``old`` (None: nothing selected).

    mode : "replace" (new), "add" (old | new), "subtract" (old & ~new),
      "invert" (~old; new ignored), "clear" (nothing)
    """
    if mode not in MODES:
        raise ToolError(f"select: mode must be one of {', '.join(MODES)}; got {mode!r}")
    ref = new if new is not None else old
    if ref is None:
        raise ToolError("select: there is no selection to combine")
    n = len(ref)
    old = np.zeros(n, dtype=bool) if old is None else np.asarray(old, dtype=bool)
    new = np.zeros(n, dtype=bool) if new is None else np.asarray(new, dtype=bool)
    if old.shape != (n,) or new.shape != (n,):
        raise ToolError(f"select: selections over different hair ({old.shape} and {new.shape} strands)")
    if mode == "replace":
        return new.copy()
    if mode == "add":
        return old | new
    if mode == "subtract":
        return old & ~new
    if mode == "invert":
        return ~old
    return np.zeros(n, dtype=bool)
