"""Rasterizers: strands to 2D hair maps (paper §3.3) and to a 3D orientation field.

Both are exact grid traversals, vectorized over all segments: a segment is
cut at every grid line (2D) or grid plane (3D) it crosses and each piece
lands in the cell it lies in, so a segment reaches every pixel or cell it
passes through, corner cuts included, and no other. Pieces shorter than
``MIN_PIECE`` cells (pixels) are ignored: a line grazing a corner closer than
that may miss the cell. Segments inside the grid that cross at most one
plane per axis (nearly all, for strands sampled finer than the grid) take a
fast path: their up to three crossings are sorted by a min/max network, in
float32 coordinates local to the start cell (~1e-7 cell). Any other segment
is cut one axis after the other, in float64. ``voxelize`` sums a strand's
stay in a cell as one chord (entry to exit crossing), which is the sum of
its pieces' vectors there; strands with a segment off the fast path are
summed piece by piece.

Everything is clipped to the box, depth included: hair outside it shows in
no map and no field cell. Strand points must be finite (ValueError).

``hair_maps`` stands in for the paper's OpenGL rendering (lines coloured by
tangent, depth test): each pixel shows the piece of hair nearest the camera
(largest z), its depth being the larger z of the piece's two ends, and its
colour the 2D direction of the whole segment (segments are straight; GL would
blend the vertex tangents). Depth ties are broken deterministically. A segment whose image is shorter than
``MIN_PROJECTED_FRACTION`` of its length points at the camera; its 2D
direction is undefined, so it is skipped by ``hair_maps`` and ``strand_mask``
alike (its neighbours on the strand cover the same pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hairsketch.core.frame import FULL, IMAGE_SIZE, Box
from hairsketch.core.strands import Strands

__all__ = [
    "HairMaps",
    "MIN_PIECE",
    "MIN_PROJECTED_FRACTION",
    "CANCEL_LENGTH",
    "distinct_counts",
    "hair_maps",
    "strand_counts",
    "strand_mask",
    "voxelize",
]

#: Pieces of a segment shorter than this many cells (pixels) are dropped.
MIN_PIECE = 1e-6
#: A segment whose 2D length is below this fraction of its 3D length is skipped in images.
MIN_PROJECTED_FRACTION = 0.01
#: A field cell whose summed direction vector is shorter than this many cells
#: (the directions inside it cancel) stays zero.
CANCEL_LENGTH = 1e-6


@dataclass(frozen=True)
class HairMaps:
    """The 2D hair maps of one view (read-only arrays).

    orientation : (2, size, size) float32, unit root-to-tip direction (x right,
        y up) of the visible segment at each pixel, zero off the mask
    mask : (size, size) bool, pixels covered by visible hair
    depth : (size, size) float32, ``Box.normalize_depth`` of the front hair z, 0 off the mask
    """

    orientation: np.ndarray
    mask: np.ndarray
    depth: np.ndarray


# -- exact traversal ---------------------------------------------------------
@dataclass(frozen=True)
class _Batch:
    """Pieces of some segments: piece ``j`` of row ``i`` is the parameter range
    ``[t[i, j], t[i, j + 1]]`` of segment ``seg[i]`` (``g[seg] -> g[seg + 1]``;
    None: row ``i`` is segment ``i``), inside flat cell ``cell[i, j]``; ``frac``
    is its share of the segment, 0 for dropped pieces.
    """

    seg: np.ndarray | None
    t: np.ndarray
    cell: np.ndarray
    frac: np.ndarray


@dataclass(frozen=True)
class _Fast:
    """The fast path: segments inside the grid crossing at most one plane per axis.

    ts, ds : ks arrays (N - 1,), the j-th crossing's segment parameter (float32,
    inf when none) and flat-cell step (int32); simple : (N - 1,) bool;
    cell_of : (N,) int32 flat cell of each vertex; seglen2 : (N - 1,) float32
    squared segment length in cells
    """

    ts: list
    ds: list
    simple: np.ndarray
    cell_of: np.ndarray
    seglen2: np.ndarray


def _fast(cols: list[np.ndarray], valid: np.ndarray, hi, strides: tuple[int, ...]) -> _Fast:
    """Find the fast segments among the ``valid`` ``i -> i + 1`` and their crossings.

    cols : K arrays (N,) float64 vertex coordinates; on the first ``len(strides)``
        axes cell ``c`` spans ``[c, c + 1)``; all K axes are clipped to ``[0, hi)``
    """
    n = len(cols[0])
    inside = np.ones(n, dtype=bool)
    for k, c in enumerate(cols):
        inside &= (c >= 0) & (c < hi[k])
    simple = valid & inside[:-1] & inside[1:]
    cell_of = np.zeros(n, dtype=np.int32)
    locs, steps = [], []
    for k, stride in enumerate(strides):
        f = np.floor(cols[k])
        locs.append((cols[k] - f).astype(np.float32))  # in [0, 1): float32 keeps ~1e-7 cell
        fi = np.clip(f, -1, hi[k]).astype(np.int32)
        st = fi[1:] - fi[:-1]
        simple &= np.abs(st) <= 1
        cell_of += np.clip(fi, 0, int(hi[k]) - 1) * np.int32(stride)
        steps.append(st)
    inf = np.float32(np.inf)
    ts, ds, seglen2 = [], [], np.zeros(n - 1, dtype=np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, stride in enumerate(strides):
            st = steps[k] * simple
            d = locs[k][1:] + st.astype(np.float32) - locs[k][:-1]  # the segment, in cells
            seglen2 += d * d
            t = ((st > 0).astype(np.float32) - locs[k][:-1]) / d  # the plane crossed, locally
            t[st == 0] = inf
            ts.append(t)
            ds.append(st * np.int32(stride))
    pairs = [(0, 1)] if len(ts) == 2 else [(0, 1), (1, 2), (0, 1)]
    for i, j in pairs:  # a min/max sorting network, the cell steps riding along
        swap = ts[i] > ts[j]
        ts[i], ts[j] = np.minimum(ts[i], ts[j]), np.maximum(ts[i], ts[j])
        ds[i], ds[j] = np.where(swap, ds[j], ds[i]), np.where(swap, ds[i], ds[j])
    return _Fast(ts, ds, simple, cell_of, seglen2)


def _fast_pieces(fast: _Fast) -> _Batch:
    """The pieces of every segment (rows that are not fast get ``frac`` 0)."""
    ks = len(fast.ts)
    m = len(fast.simple)
    t = np.empty((m, ks + 2), dtype=np.float32)
    t[:, 0], t[:, -1] = 0.0, 1.0
    cell = np.empty((m, ks + 1), dtype=np.int32)
    cell[:, 0] = fast.cell_of[:-1]
    for j in range(ks):
        t[:, j + 1] = np.minimum(fast.ts[j], 1.0)
        cell[:, j + 1] = cell[:, j] + fast.ds[j]
    frac = np.diff(t, axis=1)
    frac[(frac * np.sqrt(fast.seglen2)[:, None] < MIN_PIECE) | ~fast.simple[:, None]] = 0.0
    return _Batch(None, t, cell, frac)


def _general(a, b, hi, seg, strides) -> _Batch:
    """Any segments (M, K): clip to the grid, then cut at the planes of one axis after the other."""
    ks = len(strides)
    d = b - a
    t0, t1 = _clip(a, d, hi)
    rows = np.flatnonzero(t0 < t1)
    t0, t1 = t0[rows], t1[rows]
    for axis in range(ks):
        rows, t0, t1 = _split_axis(a[:, axis], d[:, axis], rows, t0, t1)
    tm = 0.5 * (t0 + t1)
    cells = np.floor(a[rows, :ks] + tm[:, None] * d[rows, :ks]).astype(np.int64)
    np.clip(cells, 0, hi[:ks].astype(np.int64) - 1, out=cells)
    t = np.stack([t0, t1], axis=1)
    frac = t1 - t0
    frac[frac * np.linalg.norm(d[rows, :ks], axis=1) < MIN_PIECE] = 0.0
    cell = (cells * np.asarray(strides)).sum(axis=1)
    return _Batch(seg[rows], t, cell[:, None], frac[:, None])


def _clip(a: np.ndarray, d: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Liang-Barsky: the parameter range ``[t0, t1]`` of each segment inside ``[0, hi)``."""
    moving = d != 0
    safe = np.where(moving, d, 1.0)
    ta, tb = -a / safe, (hi - a) / safe
    enter = np.where(moving, np.minimum(ta, tb), -np.inf)
    leave = np.where(moving, np.maximum(ta, tb), np.inf)
    still_out = ~moving & ((a < 0) | (a >= hi))
    t0 = np.maximum(enter.max(axis=1), 0.0)
    t1 = np.minimum(leave.min(axis=1), 1.0)
    t1[still_out.any(axis=1)] = -1.0
    return t0, t1


def _split_axis(a: np.ndarray, d: np.ndarray, seg: np.ndarray, t0: np.ndarray, t1: np.ndarray):
    """Cut pieces ``[t0, t1]`` of segments ``seg`` at the integer planes of one axis."""
    a_s, d_s = a[seg], d[seg]
    f0 = np.floor(a_s + t0 * d_s)
    f1 = np.floor(a_s + t1 * d_s)
    n = np.abs(f1 - f0).astype(np.int64)
    total = int(n.sum())
    if total == 0:
        return seg, t0, t1
    counts = n + 1
    starts = np.cumsum(counts) - counts  # first sub-piece of each piece
    owner = np.repeat(np.arange(len(seg)), n)  # piece of each cut
    j = np.arange(total) - np.repeat(np.cumsum(n) - n, n)  # cut number within its piece
    up = f1[owner] > f0[owner]
    plane = np.where(up, f0[owner] + 1.0 + j, f0[owner] - j)
    tc = (plane - a_s[owner]) / d_s[owner]
    size = len(seg) + total
    new_t0 = np.empty(size)
    new_t1 = np.empty(size)
    new_t0[starts] = t0
    new_t1[starts + n] = t1
    pos = starts[owner] + j
    new_t1[pos] = tc
    new_t0[pos + 1] = tc
    return np.repeat(seg, counts), new_t0, new_t1


# -- 2D maps ---------------------------------------------------------------
def _image_pieces(strands: Strands, size: int, box: Box):
    """The pieces of the image-visible segments, per batch.

    returns a list of (pix (P,) flat pixel ``row * size + col``, z (P,) float32
    normalized depth, -inf for dropped pieces, seg: the segment of each piece
    ``points[seg] -> points[seg + 1]``, as an array (P,) or, for a batch over
    all segments with k pieces each, the int k: piece i is in segment i // k)
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"image size must be a positive integer, got {size!r}")
    size = int(size)
    p = strands.points
    if len(p) < 2:
        return []
    _check_finite(p)
    vx, vy, vz = (p[1:, c].astype(np.float64) - p[:-1, c] for c in range(3))
    len2sq = vx * vx + vy * vy
    frac2 = MIN_PROJECTED_FRACTION**2
    valid = strands.segment_mask & (len2sq * (1.0 - frac2) > frac2 * vz * vz)
    # axes: u (column), v (row), normalized depth; u and v are split, depth only clipped
    cols = _columns(p, lambda q: box.world_to_pixel(q, size))
    z = _columns(p, lambda q: box.normalize_depth(q[..., 2]))[0]
    cols.append(z)
    hi = np.array([size, size, 1.0])
    fast = _fast(cols, valid, hi, strides=(1, size))
    batches = [_fast_pieces(fast)]
    rest = np.flatnonzero(valid & ~fast.simple)
    if rest.size:
        q = np.stack(cols, axis=1)
        batches.append(_general(q[rest], q[rest + 1], hi, rest, strides=(1, size)))
    z32, dz32 = z[:-1].astype(np.float32), (z[1:] - z[:-1]).astype(np.float32)
    out = []
    for bt in batches:
        k = bt.cell.shape[1]
        za = (z32 if bt.seg is None else z32[bt.seg])[:, None]
        dz = (dz32 if bt.seg is None else dz32[bt.seg])[:, None]
        t = np.asarray(bt.t, dtype=np.float32)
        zz = za + np.maximum(t[:, :-1] * dz, t[:, 1:] * dz)  # the nearer end of each piece
        zz[bt.frac == 0] = -np.inf
        out.append((bt.cell.ravel(), zz.ravel(), k if bt.seg is None else np.repeat(bt.seg, k)))
    return out


def _columns(points: np.ndarray, convert) -> list[np.ndarray]:
    """``convert(points)`` (a frame conversion, affine) as float64 columns (N,) each.

    The map is read off ``convert`` at the origin and the unit vectors, so the
    frame stays the one owner of the arithmetic; for an axis-aligned map each
    column costs one multiply-add on one world column.
    """
    b = np.atleast_1d(convert(np.zeros(3)))
    a = np.stack([np.atleast_1d(convert(e)) - b for e in np.eye(3)])  # (world, out)
    cols = []
    for k in range(len(b)):
        terms = [(i, a[i, k]) for i in range(3) if a[i, k] != 0]
        col = np.full(len(points), b[k])
        for i, scale in terms:
            col += points[:, i] * scale
        cols.append(col)
    return cols


def _check_finite(p: np.ndarray) -> None:
    if not np.isfinite(p).all():
        raise ValueError("strand points must be finite (found NaN or infinity)")


def _direction(strands: Strands, seg: np.ndarray) -> np.ndarray:
    """(len(seg), 2) float32 unit 2D world direction (x, y) of segments ``seg``."""
    p = strands.points
    v = p[seg + 1, :2].astype(np.float64) - p[seg, :2]
    return (v / np.hypot(v[:, 0], v[:, 1])[:, None]).astype(np.float32)


def strand_mask(strands: Strands, size: int = IMAGE_SIZE, box: Box = FULL) -> np.ndarray:
    """(size, size) bool: every pixel that some strand segment passes through, no z test.

    Equals ``hair_maps(...).mask`` when nothing occludes.
    """
    pieces = _image_pieces(strands, size, box)
    mask = np.zeros(size * size, dtype=bool)
    for pix, z, _ in pieces:
        mask[pix[z > -np.inf]] = True
    return mask.reshape(size, size)


def strand_counts(
    strands: Strands, size: int = IMAGE_SIZE, box: Box = FULL, occluder_z: np.ndarray | None = None
) -> np.ndarray:
    """(size, size) int: how many distinct strands pass through each pixel (in front of
    ``occluder_z`` when given, as :func:`hair_maps` hides hair): hair a few strands thin shows
    its strands one by one.
    """
    pieces = _image_pieces(strands, size, box)
    occ_n = None if occluder_z is None else _occluder_depth(occluder_z, size, box)
    strand_of = strands.strand_index
    keys = []
    for pix, z, seg in pieces:
        shown = z > -np.inf if occ_n is None else z > occ_n[pix]
        s = np.flatnonzero(shown) // seg if isinstance(seg, int) else seg[shown]
        keys.append(strand_of[s].astype(np.int64) * (size * size) + pix[shown])  # owner * n + bin
    if not keys:
        return np.zeros((size, size), dtype=np.int64)
    return distinct_counts(np.concatenate(keys), size * size).reshape(size, size)


def distinct_counts(keys: np.ndarray, n: int) -> np.ndarray:
    """keys (N,) int64 ``owner * n + bin`` -> (n,) int64 how many distinct owners each bin has
    (a strand counted once per pixel or cell however many of its pieces lie there)."""
    pairs = np.sort(np.asarray(keys, np.int64))
    if pairs.size:  # (a sort and a diff: numpy's hashed unique is several times slower here)
        pairs = pairs[np.r_[True, pairs[1:] != pairs[:-1]]]
    return np.bincount(pairs % n, minlength=n)


def _occluder_depth(occluder_z: np.ndarray, size: int, box: Box) -> np.ndarray:
    """The occluder's world z (size, size), -inf where none -> normalized depth, flat float32."""
    occ = np.asarray(occluder_z, dtype=np.float64)
    if occ.shape != (size, size):
        raise ValueError(f"occluder_z must have shape {(size, size)}, got {occ.shape}")
    if np.isnan(occ).any():
        raise ValueError("occluder_z contains NaN; use -inf where there is no occluder")
    return box.normalize_depth(occ).ravel().astype(np.float32)


def hair_maps(
    strands: Strands,
    size: int = IMAGE_SIZE,
    box: Box = FULL,
    occluder_z: np.ndarray | None = None,
) -> HairMaps:
    """The orientation map, mask and depth of strands already rotated into the view.

    strands : hair in view space; the camera is at +z looking toward -z,
        orthographic onto the box's x-y face
    size : image side in pixels
    occluder_z : optional (size, size) float world z of the nearest occluder
        surface (the bust), -inf where none; hair at or behind it is hidden
    returns : :class:`HairMaps`
    """
    pieces = _image_pieces(strands, size, box)
    if occluder_z is not None:
        occ_n = _occluder_depth(occluder_z, size, box)
        for pix, z, _ in pieces:
            z[z <= occ_n[pix]] = -np.inf
    zbuf = np.full(size * size, -np.inf, dtype=np.float32)
    for pix, z, _ in pieces:
        np.maximum.at(zbuf, pix, z)
    ori = np.zeros((size * size, 2), dtype=np.float32)
    for pix, z, seg in pieces:
        front = np.flatnonzero((z == zbuf[pix]) & (z > -np.inf))
        ori[pix[front]] = _direction(strands, front // seg if isinstance(seg, int) else seg[front])
    mask = zbuf > -np.inf
    maps = HairMaps(
        orientation=np.ascontiguousarray(ori.T.reshape(2, size, size)),
        mask=mask.reshape(size, size),
        depth=np.where(mask, zbuf, 0.0).astype(np.float32).reshape(size, size),
    )
    for arr in (maps.orientation, maps.mask, maps.depth):
        arr.flags.writeable = False
    return maps


# -- 3D field ----------------------------------------------------------------
def voxelize(strands: Strands, box: Box = FULL) -> np.ndarray:
    """The 3D orientation field of strands (Hair-GAN style), exact traversal.

    Each cell holds the unit average of the root-to-tip unit tangents of the
    segments crossing it, each weighted by its length inside the cell (that
    is, the normalized sum of the pieces' world vectors). Cells no strand
    crosses, and cells where the directions cancel (the sum is shorter than
    ``CANCEL_LENGTH`` cells), are zero.

    returns : (3, D, H, W) float32, components world (x, y, z)
    """
    D, H, W = box.grid_shape
    n = D * H * W
    valid = strands.segment_mask
    if not valid.any():
        return np.zeros((3, D, H, W), dtype=np.float32)
    _check_finite(strands.points)
    # segments longer than a cell would send their whole strand down the slow path;
    # cutting them (which leaves every cell's sum unchanged) keeps nearly all fast
    strands = _split_long(_clip_to_box(strands, box), box)
    valid = strands.segment_mask
    if not valid.any():
        return np.zeros((3, D, H, W), dtype=np.float32)
    p = strands.points
    pc = [p[:, c].astype(np.float64) for c in range(3)]
    # frame's cell k spans grid [k - 0.5, k + 0.5): shift so cells span [k, k + 1)
    cols = _columns(p, lambda q: box.world_to_grid(q) + 0.5)
    hi = np.array([D, H, W], dtype=np.float64)
    strides = (H * W, W, 1)
    # strands made only of fast segments are summed per visit of a cell; the rest by pieces
    of_seg = strands.strand_index[:-1]
    fast = _fast(cols, valid, hi, strides)
    slow = np.zeros(len(strands), dtype=bool)
    slow[of_seg[valid & ~fast.simple]] = True
    cell, vec = _visits(strands, pc, fast, slow, MIN_PIECE * box.cell)
    # (an empty bincount comes back as int64)
    out = [np.bincount(cell, vec[c], minlength=n).astype(np.float64, copy=False) for c in range(3)]
    rest = np.flatnonzero(valid & slow[of_seg])
    if rest.size:
        g1 = np.stack(cols, axis=1)
        bt = _general(g1[rest], g1[rest + 1], hi, rest, strides)
        for c in range(3):
            out[c] += np.bincount(
                bt.cell[:, 0], bt.frac[:, 0] * (pc[c][bt.seg + 1] - pc[c][bt.seg]), minlength=n
            )
    norm2 = out[0] ** 2 + out[1] ** 2 + out[2] ** 2
    hit = np.flatnonzero(norm2 > (CANCEL_LENGTH * box.cell) ** 2)
    field = np.zeros((3, n), dtype=np.float32)
    inv = 1.0 / np.sqrt(norm2[hit])
    for c in range(3):
        field[c, hit] = out[c][hit] * inv
    return field.reshape(3, D, H, W)


def _clip_to_box(strands: Strands, box: Box) -> Strands:
    """Strands whose segments all lie in ``box`` (a cell of margin) as they are; the others have
    their segments that leave it clipped to the box (Liang-Barsky) as separate 2-vertex strands, and
    those wholly outside dropped. Every cell's sum is unchanged; the work no longer grows with how
    far outside the box (another frame, centimetres) the strands reach."""
    p = strands.points.astype(np.float64)
    lo, hi = box.lo - box.cell, box.hi + box.cell
    inside = np.all((p >= lo) & (p <= hi), axis=1)
    seg = strands.segment_mask
    out_seg = seg & ~(inside[:-1] & inside[1:])
    if not out_seg.any():
        return strands
    bad = np.zeros(len(strands), dtype=bool)
    bad[strands.strand_index[:-1][out_seg]] = True
    keep = strands.subset(~bad) if (~bad).any() else None
    k = np.flatnonzero(seg & bad[strands.strand_index[:-1]])  # every segment of the cut strands
    a, d = p[k], p[k + 1] - p[k]
    t0, t1 = np.zeros(len(k)), np.ones(len(k))
    for axis in range(3):
        x, dx = a[:, axis], d[:, axis]
        moving = dx != 0
        safe = np.where(moving, dx, 1.0)
        ta, tb = (box.lo[axis] - x) / safe, (box.hi[axis] - x) / safe
        t0 = np.where(moving, np.maximum(t0, np.minimum(ta, tb)), t0)
        t1 = np.where(moving, np.minimum(t1, np.maximum(ta, tb)), t1)
        t1 = np.where(~moving & ((x < box.lo[axis]) | (x > box.hi[axis])), -1.0, t1)
    vis = t1 > t0
    if not vis.any():
        return keep if keep is not None else Strands.empty()
    ends = np.stack([a[vis] + t0[vis, None] * d[vis], a[vis] + t1[vis, None] * d[vis]], axis=1)
    cut = Strands.from_array(ends.astype(np.float32))
    return cut if keep is None else Strands.concatenate([keep, cut])


def _split_long(strands: Strands, box: Box, limit: float = 0.95) -> Strands:
    """Strands with every segment cut into equal parts spanning under ``limit`` cells per axis."""
    p = strands.points
    if len(p) < 2:
        return strands
    span = np.abs(np.diff(p, axis=0)).max(axis=1)
    seg = np.flatnonzero((span > limit * box.cell) & strands.segment_mask)
    if seg.size == 0:
        return strands
    pieces = np.ceil(span[seg] / (limit * box.cell)).astype(np.int64)
    extra = pieces - 1
    at = np.repeat(seg, extra)
    t = (np.arange(at.size) - np.repeat(np.cumsum(extra) - extra, extra) + 1) / np.repeat(pieces, extra)
    new = p[at] + (t[:, None] * (p[at + 1] - p[at])).astype(np.float32)
    pts = np.insert(p, at + 1, new, axis=0)
    counts = strands.counts + np.bincount(strands.strand_index[seg], extra, minlength=len(strands)).astype(
        np.int64
    )
    colors = strands.strand_colors  # geometry only: a per-vertex gradient is not needed here
    return Strands(pts, np.concatenate([[0], np.cumsum(counts)]), colors, strands.widths)


def _visits(strands: Strands, pc: list[np.ndarray], fast: _Fast, slow: np.ndarray, min_len: float):
    """The cell visits of the strands that are not ``slow`` (all their segments fast).

    Per strand the visits run root -> first crossing -> ... -> last crossing -> tip;
    each gives its cell and its chord vector (the sum of its pieces' vectors).
    pc : 3 arrays (N,) float64 world x, y, z of the vertices
    returns cell (V,) intp and vec (3, V) float64 world; dropped visits have vec 0
    """
    ks = len(fast.ts)
    t_all = np.stack(fast.ts, axis=1)
    after = np.empty((len(t_all), ks), dtype=np.int32)  # the cell entered at each crossing
    after[:, 0] = fast.cell_of[:-1] + fast.ds[0]
    for j in range(1, ks):
        after[:, j] = after[:, j - 1] + fast.ds[j]
    idx = np.flatnonzero(t_all < np.inf)  # crossings, in order along each strand
    seg = idx // ks
    of_event = strands.strand_index[seg]
    if slow.any():
        keep = ~slow[of_event]
        idx, seg, of_event = idx[keep], seg[keep], of_event[keep]
    t = t_all.ravel()[idx].astype(np.float64)
    good = np.flatnonzero(~slow & (strands.counts >= 2))
    rank = np.zeros(len(strands), dtype=np.int64)
    rank[good] = np.arange(len(good))
    count = np.bincount(rank[of_event], minlength=len(good))
    start = np.cumsum(count + 2) - (count + 2)
    pos = np.arange(len(idx)) + 2 * rank[of_event] + 1
    first, last = strands.offsets[good], strands.offsets[good + 1] - 1
    size = len(idx) + 2 * len(good)
    if size == 0:
        return np.zeros(0, dtype=np.intp), np.zeros((3, 0))
    cell = np.empty(size, dtype=np.intp)
    cell[start], cell[pos], cell[start + count + 1] = fast.cell_of[first], after.ravel()[idx], -1
    vec = np.empty((3, size - 1))
    len2 = np.zeros(size - 1)
    b = np.empty(size)
    for c in range(3):
        b[start], b[start + count + 1] = pc[c][first], pc[c][last]
        b[pos] = pc[c][seg] + t * (pc[c][seg + 1] - pc[c][seg])
        np.subtract(b[1:], b[:-1], out=vec[c])
        len2 += vec[c] ** 2
    drop = (cell[:-1] < 0) | (len2 < min_len**2)  # tip -> next root, or too short
    vec[:, drop] = 0.0
    return np.maximum(cell[:-1], 0), vec
