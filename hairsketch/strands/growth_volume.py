"""The field prepared for strand growth, and the bust collider (paper §4.3).

``Volume`` holds the orientation field with the bust's signed distance as a
fourth channel, so one trilinear gather per point serves both; ``Collider``
keeps grown vertices outside the bust; ``scalp_fill`` gives the empty cells
on the scalp under the hair a direction. Used by ``growth.py``.

Beyond §4.3, a ``Volume`` may carry an :class:`ImageGuide`: the input view's dense 2D map at
its own resolution (128 px, two pixels a cell of the 64-cell field) and the cells it steers
(the contour's visible cells, :func:`~hairsketch.models.contour.constrain`). In those cells
the field's ``(x, y)`` direction is the map's, bilinear between pixel centres, keeping the
trilinear field's ``z`` and length: strands in the visible layer follow the strokes and the
map between the cells' centres, where the cell-mean direction of the field alone smooths a
stroke's turns over 2 x 2 pixels.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from hairsketch.core.field import OrientationField
from hairsketch.core.frame import FULL, Box, box_for_grid

__all__ = ["ROOT_OFFSET", "Collider", "GrowthError", "ImageGuide", "Volume", "scalp_fill"]

#: Roots are pushed out to at least this signed distance (world units).
ROOT_OFFSET = 1e-5
_FAR = np.float32(1e3)  # the distance channel without a bust


class GrowthError(ValueError):
    """A field or a growth setting that cannot be grown from."""


# -- the prepared field ------------------------------------------------------
def _checked_field(field) -> tuple[np.ndarray, Box]:
    """(3, D, H, W) float32 data and its box, from an OrientationField or an array."""
    if isinstance(field, OrientationField):
        return field.data, field.box
    a = np.asarray(field)
    if a.ndim != 4 or a.shape[0] != 3:
        raise GrowthError(f"a field must have shape (3, D, H, W), got {a.shape}")
    if not np.issubdtype(a.dtype, np.floating):
        raise GrowthError(f"a field must hold floats, got {a.dtype}")
    nan = int(np.count_nonzero(np.isnan(a)))
    if nan:
        raise GrowthError(f"the field holds {nan} NaN values; growth needs a finite field")
    if not np.isfinite(a).all():
        raise GrowthError("the field holds infinite values; growth needs a finite field")
    try:
        box = box_for_grid(a.shape[1:])
    except ValueError as exc:
        raise GrowthError(str(exc)) from None
    return np.asarray(a, dtype=np.float32), box


class ImageGuide(NamedTuple):
    """The input view's map at its own resolution, for the cells it steers (module doc)."""

    orientation: np.ndarray
    """(2, S, S) float: the map's x and y (world axes, y up; row 0 at the top), zero off the hair;
    ``S`` a multiple of the field's ``W``."""
    cells: np.ndarray
    """(D, H, W) bool: the cells whose ``(x, y)`` direction the map gives."""


#: Where the bilinear map is shorter than this (a parting, the outline's edge) the field keeps its own.
GUIDE_MIN = 0.25


class _Guide:
    """An :class:`ImageGuide` laid out for :meth:`Volume.sample` (padded grids, one gather)."""

    def __init__(self, guide: ImageGuide, dims: np.ndarray):
        o = np.asarray(guide.orientation, np.float32)
        cells = np.asarray(guide.cells, bool)
        D, H, W = (int(x) for x in dims)
        if o.ndim != 3 or o.shape[0] != 2 or o.shape[1] != o.shape[2] or o.shape[1] % W or H != W:
            raise GrowthError(f"an image guide's map must be (2, S, S), S a multiple of {W}; got {o.shape}")
        if cells.shape != (D, H, W):
            raise GrowthError(f"an image guide's cells must be {(D, H, W)}, got {cells.shape}")
        if not np.isfinite(o).all():
            raise GrowthError("an image guide's map holds NaN or infinite values")
        self.size = o.shape[1]
        self.k = np.float32(self.size / W)  # pixels per cell
        self.cells = np.pad(cells, 2).ravel()  # flat as Volume's padded cells
        table = np.zeros((self.size + 2, self.size + 2, 2), np.float32)  # zero beyond the image
        table[1:-1, 1:-1] = np.moveaxis(o, 0, -1)
        self.table = table.reshape(-1, 2).view(np.complex64).ravel()
        self.stride = self.size + 2

    def steer(self, g: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """g (2, N): padded grid (h, w) of the points; xy (2, N) the field's -> the steered xy."""
        px = (g - np.float32(1.5)) * self.k + np.float32(0.5)  # pixel centres at integers, +1 pad
        np.clip(px, 0.0, np.float32(self.size + 1 - 1e-3), out=px)
        f = np.floor(px)
        t = px - f
        i = (f[0] * self.stride + f[1]).astype(np.int64)
        c = self.table[np.stack([i, i + 1, i + self.stride, i + self.stride + 1])]  # (4, N)
        c = c.view(np.float32).reshape(4, -1, 2)
        top = c[0] + (c[1] - c[0]) * t[1][:, None]
        bot = c[2] + (c[3] - c[2]) * t[1][:, None]
        m = (top + (bot - top) * t[0][:, None]).T  # (2, N)
        norm = np.sqrt(np.einsum("ij,ij->j", m, m))
        length = np.sqrt(np.einsum("ij,ij->j", xy, xy))
        return np.where(norm > GUIDE_MIN, m * (length / np.maximum(norm, 1e-6)), xy)


def _grid_map(box: Box) -> tuple[np.ndarray, np.ndarray]:
    """The frame's affine world -> grid map of ``box``: ``grid = M @ world + c`` (M (3, 3), c (3,))."""
    c = box.world_to_grid(np.zeros(3))
    return np.stack([box.world_to_grid(e) - c for e in np.eye(3)], axis=1), c


class Volume:
    """A field prepared for growth, with the bust's signed distance alongside.

    field : OrientationField or (3, D, H, W) float array (FULL or HALF grid)
    bust : sampled as a 4th channel at the field's cell centres; None: far everywhere
    guide : an :class:`ImageGuide` (module doc), or None
    """

    def __init__(self, field, bust=None, guide: ImageGuide | None = None):
        data, box = _checked_field(field)
        self.data, self.box, self.bust = data, box, bust
        D, H, W = box.grid_shape
        self.dims = np.array([D, H, W])
        self.valid = np.einsum("cdhw,cdhw->dhw", data, data) >= 0.5  # (D, H, W), paper §4.3
        # padded by two cells, so a step from inside the box never leaves the table
        self._valid_pad = np.pad(self.valid, 2).ravel()
        table = np.zeros((D + 4, H + 4, W + 4, 4), dtype=np.float32)  # the field is 0 beyond its cells
        table[2:-2, 2:-2, 2:-2, :3] = np.moveaxis(data, 0, -1)
        table[..., 3] = _FAR if bust is None else _padded_distance(bust, box)
        self._table = table.reshape(-1, 4).view(np.complex128).ravel()  # a cell's 4 floats in one gather
        #: how much the distance channel may exceed ``Bust.sdf``: exact on FULL (the bust's
        #: own nodes), interpolated between HALF cell centres otherwise
        self.sdf_slack = 0.0 if box == FULL else 0.5 * box.cell
        m, c = _grid_map(box)
        # float32 from here: 1e-5 cells of precision, half the memory traffic
        self._m, self._c = m.astype(np.float32), (c + 2.0)[:, None].astype(np.float32)  # cells at 2..n+1
        self._hi = (self.dims + 3.0 - 1e-3)[:, None].astype(np.float32)
        self._strides = np.array([(H + 4) * (W + 4), W + 4, 1], dtype=np.float32)
        s = self._strides.astype(np.int64)
        self._corners = np.array([i * s[0] + j * s[1] + k for i in (0, 1) for j in (0, 1) for k in (0, 1)])[
            :, None
        ]
        self._guide = None if guide is None else _Guide(guide, self.dims)

    def sample(self, points: np.ndarray, clip: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The field and bust distance at world points (3, N) float32.

        clip : False only for points within one cell of the box (the tracer's
          steps): others then read a wrong but harmless value
        returns : (4, N) float32 (field x, y, z; signed distance), and the
          nearest cells (N,) int64 (:meth:`padded_cells`; ``valid_padded`` there
          says inside the box and valid)
        """
        g = self._m @ points + self._c
        if clip:
            np.minimum(np.maximum(g, 0.0, out=g), self._hi, out=g)
        f = np.floor(g)
        t = g - f
        near = (self._strides @ np.floor(g + 0.5)).astype(np.int64)
        c = np.take(self._table, (self._strides @ f).astype(np.int64) + self._corners, mode="clip")
        c = np.ascontiguousarray(c.view(np.float32).reshape(8, -1, 4).transpose(0, 2, 1))  # (8, 4, N)
        c = c[0::2] + (c[1::2] - c[0::2]) * t[2]  # along w
        c = c[0::2] + (c[1::2] - c[0::2]) * t[1]  # along h
        np.clip(near, 0, self._valid_pad.size - 1, out=near)
        out = c[0] + (c[1] - c[0]) * t[0]  # along d
        if self._guide is not None:
            hit = np.flatnonzero(self._guide.cells[near])
            if hit.size:
                out[:2, hit] = self._guide.steer(g[1:, hit], out[:2, hit])
        return out, near

    def padded_cells(self, points: np.ndarray) -> np.ndarray:
        """(N,) int64 nearest cell of world points (3, N) float32, flat in the grid padded by 2.

        Points outside the box land in the padding (clipped to it).
        """
        g = self._m @ points + self._c
        np.minimum(np.maximum(g, 0.0, out=g), self._hi, out=g)
        return (self._strides @ np.floor(g + 0.5)).astype(np.int64)

    @property
    def valid_padded(self) -> np.ndarray:
        """(n_padded,) bool, ``valid`` padded by 2 cells of False, flat."""
        return self._valid_pad

    def unpad(self, padded: np.ndarray) -> np.ndarray:
        """(N, 3) int64 cells ``(d, h, w)`` of flat padded cell indices (N,) (real cells only)."""
        D, H, W = self.dims
        return np.stack(np.unravel_index(padded, (D + 4, H + 4, W + 4)), axis=1) - 2

    def cell_index(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) int64 nearest cell ``(d, h, w)`` of world points (N, 3); -1 or n outside."""
        m, c = self._m.astype(np.float64), self._c.astype(np.float64)
        g = np.floor(m @ np.asarray(points, dtype=np.float64).reshape(-1, 3).T + c - 1.5)
        return np.clip(g, -1, self.dims[:, None]).astype(np.int64).T

    def flat_cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat index (N,) int64 into the (D, H, W) grid of world points (N, 3), and inside (N,) bool."""
        c = self.cell_index(points)
        inside = np.all((c >= 0) & (c < self.dims), axis=1)
        return np.ravel_multi_index(tuple(np.clip(c, 0, self.dims - 1).T), tuple(self.dims)), inside


@functools.lru_cache(maxsize=4)
def _padded_distance(bust, box: Box) -> np.ndarray:
    """(D + 4, H + 4, W + 4) float32 ``bust.sdf`` at the cell centres, edge-padded by 2."""
    if box == FULL:
        sdf = _distance_table(bust)[0].reshape(FULL.grid_shape)
    else:
        sdf = bust.sdf(box.cell_centers()).astype(np.float32)
    return np.pad(sdf, 2, mode="edge")


def scalp_fill(field, bust, roots: np.ndarray, reach: float, layer: float) -> np.ndarray:
    """The field with the empty scalp under the hair filled (beyond §4.3).

    A root whose cells are invalid for ``layer`` cells along its normal grows nothing, and a
    network's field is often thin or empty right on the scalp (the nape, the temples) under
    hair that is there a cell or two farther out. Here every invalid cell within ``layer``
    cells of a root, and within ``reach`` cells of a valid cell, takes that nearest valid
    cell's direction without its part into the bust (the normal where little is left), plus
    the unit vector toward that cell, unit: along the scalp and up into the hair. Cells
    farther than ``reach`` from any hair stay empty (a bald scalp stays bald).

    field : OrientationField or (3, D, H, W); roots : (R, 3) world, on the scalp
    returns : (3, D, H, W) float32, a copy (the field's own data when nothing is filled)
    """
    from scipy.ndimage import distance_transform_edt

    data, box = _checked_field(field)
    valid = np.einsum("cdhw,cdhw->dhw", data, data) >= 0.5
    if not valid.any() or len(roots) == 0:
        return data
    m, c = _grid_map(box)
    dims = np.array(box.grid_shape)
    g = np.rint(m @ np.asarray(roots, np.float64).T + c[:, None]).astype(np.int64)
    g = g[:, np.all((g >= 0) & (g < dims[:, None]), axis=0)]
    pad = int(np.ceil(max(layer, reach))) + 1  # work in the roots' bounding box only
    lo = np.maximum(g.min(1) - pad, 0)
    hi = np.minimum(g.max(1) + pad + 1, dims)
    win = tuple(slice(a, b) for a, b in zip(lo, hi, strict=True))
    at_root = np.zeros(hi - lo, bool)
    at_root[tuple(g - lo[:, None])] = True
    v = valid[win]
    near = (distance_transform_edt(~at_root) <= layer) & ~v
    if not near.any() or not v.any():
        return data
    dist, nearest = distance_transform_edt(~v, return_indices=True)
    cells = np.flatnonzero(near & (dist <= reach))
    if cells.size == 0:
        return data
    loc = np.stack(np.unravel_index(cells, v.shape))  # (3, K) in the window
    src = nearest[(slice(None), *loc)] + lo[:, None]  # (3, K) the nearest valid cells
    d = data[(slice(None), *src)].astype(np.float64)
    d /= np.maximum(np.linalg.norm(d, axis=0), 1e-12)
    n = _sdf_gradient(bust, box, loc + lo[:, None], m)
    t = d - np.minimum(np.einsum("ik,ik->k", d, n), 0.0) * n  # no part into the bust
    tn = np.linalg.norm(t, axis=0)
    t = np.where(tn > 0.3, t / np.maximum(tn, 1e-12), n)  # straight into it: out along the normal
    here = loc + lo[:, None]
    up = (box.grid_to_world(src.T) - box.grid_to_world(here.T)).T  # toward the hair
    d = t + up / np.maximum(np.linalg.norm(up, axis=0), 1e-12)
    d /= np.maximum(np.linalg.norm(d, axis=0), 1e-12)
    out = data.copy()
    out[(slice(None), *(loc + lo[:, None]))] = d.astype(np.float32)
    return out


def _sdf_gradient(bust, box: Box, cells: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(3, K) unit world gradient of the bust's distance at cells (3, K) int64 (central differences)."""
    sdf = _padded_distance(bust, box)  # padded by 2: neighbours of real cells are in it
    i = cells + 2
    grad = np.stack(
        [sdf[tuple(i + e[:, None])] - sdf[tuple(i - e[:, None])] for e in np.eye(3, dtype=np.int64)]
    )
    w = m.T @ grad
    return w / np.maximum(np.linalg.norm(w, axis=0), 1e-12)


# -- the bust ------------------------------------------------------------------
class Collider:
    """Pushes points to ``offset`` (world) outside the bust along the distance gradient.

    The bust's distance grid has its nodes at FULL cell centres (see
    :mod:`hairsketch.core.bust`), so trilinear interpolation of ``Bust.sdf``
    there is ``Bust.sdf`` inside the FULL box; its gradient is exact too. Up to
    six Newton steps, then the bust's own ``project_out`` for what is left.
    """

    def __init__(self, bust, offset: float):
        self.bust, self.offset = bust, float(offset)
        self._table, (self._m, c) = _distance_table(bust)
        self._c = c[:, None]
        D, H, W = FULL.grid_shape
        self._hi = (np.array([D, H, W]) - 1.000001)[:, None]
        self._strides = np.array([H * W, W, 1], dtype=np.float64)
        s = self._strides.astype(np.int64)
        self._corners = np.array([i * s[0] + j * s[1] + k for i in (0, 1) for j in (0, 1) for k in (0, 1)])[
            :, None
        ]

    def _gather(self, points: np.ndarray):
        g = self._m @ points + self._c
        np.minimum(np.maximum(g, 0.0, out=g), self._hi, out=g)
        f = np.floor(g)
        c = self._table[(self._strides @ f).astype(np.int64) + self._corners].astype(np.float64)
        return c, g - f

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (N,) float64 at world points (3, N) (``Bust.sdf`` inside the FULL box)."""
        c, (a, b, e) = self._gather(points)
        c = c[0::2] + (c[1::2] - c[0::2]) * e
        c = c[0::2] + (c[1::2] - c[0::2]) * b
        return c[0] + (c[1] - c[0]) * a

    def distance_and_gradient(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (N,) and its world gradient (3, N), float64, at world points (3, N)."""
        c, (a, b, e) = self._gather(points)
        c4 = c[0::2] + (c[1::2] - c[0::2]) * e  # along w: index 2 d + h
        c2 = c4[0::2] + (c4[1::2] - c4[0::2]) * b  # along h: index d
        dw = c[1::2] - c[0::2]
        dgrid = np.empty((3, len(a)))
        dgrid[0] = c2[1] - c2[0]
        dgrid[1] = (1 - a) * (c4[1] - c4[0]) + a * (c4[3] - c4[2])
        dgrid[2] = (1 - a) * ((1 - b) * dw[0] + b * dw[1]) + a * ((1 - b) * dw[2] + b * dw[3])
        return c2[0] + (c2[1] - c2[0]) * a, self._m.T @ dgrid

    def push(self, points: np.ndarray) -> np.ndarray:
        """points (3, N) world -> (3, N) float64 at ``sdf >= offset`` (unchanged where already)."""
        q = np.array(points, dtype=np.float64)
        target = self.offset * (1.0 + 1e-3) + 1e-9  # a hair past the offset
        todo = np.arange(q.shape[1])
        for _ in range(6):  # Newton steps along the gradient
            s, g = self.distance_and_gradient(q[:, todo])
            low = s < self.offset
            todo, s, g = todo[low], s[low], g[:, low]
            if todo.size == 0:
                return q
            q[:, todo] += (target - s) * g / np.maximum(np.einsum("ij,ij->j", g, g), 1e-12)
        todo = todo[self.distance(q[:, todo]) < self.offset]
        if todo.size:  # a flat or misleading gradient: the bust's own projection
            q[:, todo] = self.bust.project_out(q[:, todo].T, target, iterations=16).T
        return q


def prepare_tables(bust) -> None:
    """Compute (or read from the disk cache) the tables growth needs for ``bust``, now."""
    _padded_distance(bust, FULL)  # the distance table, and the bust's own grid under it


@functools.lru_cache(maxsize=4)
def _distance_table(bust):
    """``bust.sdf`` at FULL cell centres, flat float32, and FULL's world -> grid map."""
    n = int(np.prod(FULL.grid_shape))

    def make():  # a Bust or a ViewedBust: one affine resampling of its distance grid
        return np.ascontiguousarray(bust.sdf_cells(FULL), np.float32).ravel()

    if hasattr(bust, "stored"):  # a Bust: the disk cache (core/bust_cache.py), ms in a new process
        sdf = bust.stored("full-sdf", make, lambda t: t.shape == (n,) and t.dtype == np.float32)
    else:  # a bust seen in another view (pipeline.ViewedBust): per process only
        sdf = make()
        sdf.flags.writeable = False
    return sdf, _grid_map(FULL)
