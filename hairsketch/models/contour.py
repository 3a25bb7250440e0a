"""The user's contour as a constraint on the single-view field and strands (beyond the paper).

The paper makes O2VNet's field agree with the input view through its
projection losses. At this project's training budget the network's field
matches the drawn hair region at about 0.8 IoU and its visible layer turns
some 16° away from the orientation map (docs/MODELS.md), so the
single-view build also applies the input view's mask ``I_M`` and dense map
``Lambda`` directly, in that view (camera at +z, arrays ``(D, H, W)``, a
field column ``(h, w)`` covering ``k x k`` image pixels, ``k = S / W``):

* **carve**: a cell in front of the bust in its column (or in a column
  with no bust) whose column has no pixel in the mask dilated by
  ``margin`` pixels is emptied: it would show as hair outside the contour.
  Cells behind the bust stay (hair behind the head is hidden there).
* **fill**: in columns with a mask pixel, a cell facing the camera is
  occupied from ``fill`` times the model's occupancy threshold on (the
  contour says there is hair in these columns). *Facing*: in front of the
  bust, or, in a column with no bust, in front of the box's middle plane
  (the hair beside the head has a front layer and a back layer; the back
  one is the back view's, not this view's). The fill respects the bust's
  profile (beyond the earlier fill, issue 18): a cell more than ``fill_depth``
  cells in front of the bust's front-most surface in its row (the profile a
  side view shows: the nose, the chin, the forehead) is not filled, so the
  front hair does not stand out like a visor in the side views.
* **steer**: the occupied facing cells of those columns take the map's
  ``(x, y)`` direction (the k x k mean of its pixels, unit), keeping their
  own ``z``: ``(m_x s, m_y s, z)``, ``s = sqrt(1 - z^2)``. A cell covers 2 x 2 pixels of
  the map, so its mean smooths a stroke's turns: with ``detail`` (the default) growth follows
  the map itself in the steered cells, bilinear between its pixels (:meth:`Constrained.guide`,
  :class:`~hairsketch.strands.growth_volume.ImageGuide`).
* **trim** (strands, :func:`trim_to_contour`): a strand is cut before its
  first vertex, or after the first vertex of its first segment whose
  midpoint, is in front of the bust and projects outside the dilated mask.
  Beside the bust (a pixel with no bust behind it) only the front layer is
  cut, in front of the box's middle plane, as for the fill: the drawn
  outline's gaps between the side hair and the neck say nothing of the back
  layer, and cutting it there opened see-through slits in the back and side
  views (issue 18; ``trim_back=True`` is the earlier trim). That holds in the
  outline's gaps only (``trim_outer``, the default): beside the bust and
  outside its gaps (:func:`~hairsketch.core.gaps.gap_pixels` of the mask and
  the bust: holes, and slits up to ``MAX_GAP`` px between the hair and the
  bust or the hair) every layer is cut, so the back layer no longer shows as a
  pixel's ring around the drawn silhouette (the crown, the outer sides).

``build_from_maps(contour=None)`` builds from the network alone; the eval
reports both (``hairsketch eval pipeline``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt, maximum_filter

from hairsketch.core.frame import Box, box_for_grid
from hairsketch.core.gaps import gap_pixels
from hairsketch.core.strands import Strands
from hairsketch.strands.growth_volume import ImageGuide

__all__ = ["Constrained", "ContourConfig", "constrain", "trim_to_contour"]


@dataclass(frozen=True)
class ContourConfig:
    """How the input view's mask and map constrain the build (module doc)."""

    fill: float = 0.1
    """Occupancy threshold in the mask's columns, as a factor of the model's (1: no fill)."""
    steer: bool = True
    """Give the visible cells of the mask's columns the map's (x, y) direction."""
    detail: bool = True
    """With ``steer``: strands growing through the steered cells follow the map at its own
    resolution, bilinear between its pixels, not the cells' mean
    (:class:`~hairsketch.strands.growth_volume.ImageGuide`)."""
    trim: bool = True
    """Cut strands where they would show outside the contour."""
    margin: int = 0
    """Pixels the mask is dilated by before carving and trimming."""
    trim_back: bool = False
    """Trim also the back layer beside the bust (behind the box's middle plane)."""
    surface: bool = False
    """Steer also the z: the visible cells' direction follows the slope of the hair's front surface
    along the map, so strands stay on the shell (else each keeps the network's z)."""
    fill_depth: float | None = 2.0
    """The fill reaches at most this many cells in front of the bust's profile in each row (None: up
    to the box's front)."""
    scalp_keep: float = 2.0
    """The trim never cuts a strand within this many cells (FULL) of its root while it lies that
    close to the bust: a hand-drawn outline a little inside the hair's top edge leaves the roots
    there covered instead of bald (0: the trim cuts anywhere)."""
    trim_outer: bool = True
    """Without ``trim_back``: beside the bust the back layer is kept only in the outline's gaps
    (holes and slits between the hair and the bust), and cut elsewhere outside the outline; False:
    kept wherever there is no bust behind."""
    pull: float = 2.0
    """A vertex the trim would cut that shows within this many pixels outside the outline (not in
    its gaps) is moved into the nearest pixel inside instead, and its strand goes on (0: cut)."""

    def __post_init__(self):
        if not 0.0 < self.fill <= 1.0:
            raise ValueError(f"contour fill must be in (0, 1], got {self.fill!r}")
        if self.fill_depth is not None and not self.fill_depth >= 0:
            raise ValueError(f"contour fill_depth must be >= 0 cells or None, got {self.fill_depth!r}")
        if self.margin < 0:
            raise ValueError(f"contour margin must be >= 0 pixels, got {self.margin!r}")
        if not self.pull >= 0:
            raise ValueError(f"contour pull must be >= 0 pixels, got {self.pull!r}")
        if not self.scalp_keep >= 0:
            raise ValueError(f"contour scalp_keep must be >= 0 cells, got {self.scalp_keep!r}")


def _blocks(image: np.ndarray, w: int) -> np.ndarray:
    """(..., S, S) -> (..., W, W, k, k): the k x k pixels under each field column."""
    s = image.shape[-1]
    k = s // w
    if k * w != s:
        raise ValueError(f"contour: a {s} px image does not tile a {w}-column field")
    return image.reshape(*image.shape[:-2], w, k, w, k).swapaxes(-3, -2)


def _near(mask: np.ndarray, margin: int) -> np.ndarray:
    """(S, S) bool: the mask dilated by ``margin`` pixels."""
    mask = np.asarray(mask, bool)
    return binary_dilation(mask, iterations=margin) if margin else mask


def _cell_z(box: Box) -> np.ndarray:
    """(D,) world z of the cell centres along the depth axis."""
    d = np.arange(box.grid_shape[0], dtype=np.float64)
    return box.grid_to_world(np.stack([d, 0 * d, 0 * d], -1))[:, 2]


def _in_front(box: Box, bust_z: np.ndarray) -> np.ndarray:
    """(D, H, W) bool: a cell's centre is nearer the camera than the bust in its column."""
    return _cell_z(box)[:, None, None] > bust_z[None]


def _within_profile(box: Box, bust_z: np.ndarray, depth: float) -> np.ndarray:
    """(D, H, 1) bool: a cell is at most ``depth`` cells in front of the bust's front-most z in
    its row (rows without bust take the nearest row's); all True without a bust."""
    prof = np.max(np.where(np.isfinite(bust_z), bust_z, -np.inf), axis=1)  # (H,)
    rows = np.flatnonzero(np.isfinite(prof))
    if rows.size == 0:
        return np.ones((box.grid_shape[0], bust_z.shape[0], 1), bool)
    prof = np.interp(np.arange(len(prof)), rows, prof[rows])  # held at the ends
    return (_cell_z(box)[:, None] <= prof[None] + depth * box.cell)[..., None]


class Constrained(NamedTuple):
    """What :func:`constrain` makes of a raw field."""

    field: np.ndarray
    """(3, D, H, W) float32, unit cells, zero elsewhere."""
    steered: np.ndarray
    """(D, H, W) bool: the cells that took the map's direction (none without ``steer``)."""

    def guide(self, orientation: np.ndarray, mask: np.ndarray) -> ImageGuide:
        """The :class:`~hairsketch.strands.growth_volume.ImageGuide` of the map ``orientation``
        (2, S, S) on ``mask`` (S, S) for the steered cells: growth follows the map at its own
        resolution there (:attr:`ContourConfig.detail`)."""
        o = np.where(np.asarray(mask, bool), np.asarray(orientation, np.float32), 0.0)
        return ImageGuide(o.astype(np.float32), self.steered)


def constrain(
    raw: np.ndarray,
    threshold: float,
    mask: np.ndarray,
    orientation: np.ndarray,
    bust_z: np.ndarray,
    config: ContourConfig = ContourConfig(),
    fill_mask: np.ndarray | None = None,
) -> Constrained:
    """A raw network field constrained by the contour (module doc), and the cells it steered.

    raw : (3, D, H, W) float32, the network's output (view space)
    threshold : the model's occupancy threshold on ``|v|^2``
    mask : (S, S) bool, the hair mask; orientation : (2, S, S) the dense map
    bust_z : (H, W) world z of the bust's front surface per column, -inf where none
      (``Bust.front_z(view, W, box)``)
    fill_mask : (S, S) bool, the columns the fill reaches (None: the mask's); an Update fills
      only what its outline adds to the hair's silhouette
    returns : :class:`Constrained`
    """
    box = box_for_grid(raw.shape[1:])
    w = raw.shape[-1]
    mask = np.asarray(mask, bool)
    inside = _blocks(mask, w).any((-2, -1))
    near = _blocks(_near(mask, config.margin), w)
    bust_z = np.asarray(bust_z, np.float64)
    front = _in_front(box, bust_z)
    # fill and steer: beside the bust, the front half of the box stands for "in front of it"
    facing = _in_front(box, np.where(np.isfinite(bust_z), bust_z, box.center[2]))
    length2 = (raw**2).sum(0)
    fills = inside if fill_mask is None else _blocks(np.asarray(fill_mask, bool), w).any((-2, -1))
    fill = fills[None] & facing
    if config.fill_depth is not None:
        fill &= _within_profile(box, bust_z, config.fill_depth)
    cut = np.where(fill, threshold * config.fill, threshold)
    occupied = (length2 >= cut) & ~(front & ~near.any((-2, -1))[None])
    out = np.where(occupied, raw / np.sqrt(np.maximum(length2, 1e-12)), 0.0).astype(np.float32)
    sel = np.zeros(occupied.shape, bool)
    if config.steer:
        m = _blocks(np.asarray(orientation, np.float32) * mask, w).mean((-2, -1))
        norm = np.sqrt((m**2).sum(0))
        has = inside & (norm > 0.25)
        m = m / np.maximum(norm, 1e-6)
        sel = occupied & facing & has[None]
        if config.surface:
            z = _surface_z(occupied & facing, m)
            out[0] = np.where(sel, m[0][None], out[0])
            out[1] = np.where(sel, m[1][None], out[1])
            out[2] = np.where(sel, z[None], out[2])
            out = np.where(sel[None], out / np.sqrt(np.maximum((out**2).sum(0), 1e-12)), out)
        else:
            s = np.sqrt(np.maximum(1.0 - out[2] ** 2, 0.0))
            out[0] = np.where(sel, m[0][None] * s, out[0])
            out[1] = np.where(sel, m[1][None] * s, out[1])
    return Constrained(out.astype(np.float32, copy=False), sel)


def _surface_z(cells: np.ndarray, m: np.ndarray, sigma: float = 1.5, max_slope: float = 2.0) -> np.ndarray:
    """(H, W) the z that keeps a step along the map's unit (x, y) ``m`` (2, H, W) on the hair's
    visible surface: the front-most of ``cells`` (D, H, W) bool per column, smoothed, as a depth
    map F(h, w) in cells (d toward the camera, h down, w along x), so a step ``(m_x, m_y)`` moves
    ``dF = F_w m_x - F_h m_y`` toward the camera."""
    from scipy.ndimage import gaussian_filter

    d = np.arange(cells.shape[0], dtype=np.float64)[:, None, None]
    has = cells.any(axis=0)
    top = np.where(cells, d, -1.0).max(axis=0)
    weight = gaussian_filter(has.astype(np.float64), sigma)
    depth = gaussian_filter(np.where(has, top, 0.0), sigma) / np.maximum(weight, 1e-6)
    f_h, f_w = np.gradient(depth)
    z = f_w * m[0] - f_h * m[1]
    return np.where(has, np.clip(z, -max_slope, max_slope), 0.0)


def trim_to_contour(
    strands: Strands,
    mask: np.ndarray,
    bust_z: np.ndarray,
    box: Box,
    margin: int = 0,
    back: bool = True,
    keep: np.ndarray | None = None,
    outer: bool = False,
    pull: float = 0.0,
) -> Strands:
    """Strands (view space) cut before their first vertex, or after the first vertex of
    their first segment whose midpoint, shows outside the mask.

    mask : (S, S) bool; bust_z : (S, S) world z of the bust per pixel, -inf where none
    (``Bust.front_z(view, S, box)``). A vertex shows when it is in front of the bust
    there; one outside the image shows too. ``back`` False: beside the bust only a vertex
    in front of the box's middle plane shows (the module doc); with ``outer`` that holds in
    the gaps of the mask (:func:`~hairsketch.core.gaps.gap_pixels` of the dilated mask and
    the bust) only, and beside the bust elsewhere every vertex shows. ``keep`` (N,) bool:
    vertices never cut (nor their segments). ``pull`` (pixels): a vertex that shows at most
    this far outside the mask, not in its gaps, is moved into the nearest mask pixel first
    (:func:`_pull_in`), so a strand that grazes the outline keeps the hair it grows after.
    Strands left with one vertex are dropped.
    """
    if len(strands) == 0:
        return strands
    s = mask.shape[0]
    near = _near(mask, margin)
    bust_z = np.asarray(bust_z, np.float64)
    body = np.isfinite(bust_z)
    gaps = gap_pixels(near, body) & ~near & ~body if (outer and not back) or pull > 0 else None
    shown_z = bust_z  # a vertex in front of this shows
    if not back:
        plane = np.full(bust_z.shape, box.center[2])
        if outer:
            plane[~gaps] = -np.inf
        shown_z = np.where(body, bust_z, plane)

    def shows_outside(points: np.ndarray) -> np.ndarray:
        uv = np.floor(box.world_to_pixel(points, s)).astype(np.int64)
        inside = np.all((uv >= 0) & (uv < s), axis=1)
        u, v = np.clip(uv[:, 0], 0, s - 1), np.clip(uv[:, 1], 0, s - 1)
        return (~inside | (points[:, 2] > shown_z[v, u])) & ~(inside & near[v, u])

    big = np.iinfo(np.int64).max
    local = np.arange(strands.n_points) - np.repeat(strands.offsets[:-1], strands.counts)
    kept = np.zeros(strands.n_points, bool) if keep is None else np.asarray(keep, bool)
    out = shows_outside(strands.points) & ~kept
    if pull > 0:  # a pulled vertex lies in a mask pixel now: it no longer shows
        strands, moved = _pull_in(strands, near, gaps, bust_z, box, out, pull)
        out[moved] = False
    first = np.minimum.reduceat(np.where(out, local, big), strands.offsets[:-1])
    # a segment's midpoint outside keeps only the segment's first vertex and those before it
    a = np.flatnonzero(strands.segment_mask)
    b = a + 1
    mid = np.full(strands.n_points, big)
    out = shows_outside(0.5 * (strands.points[a] + strands.points[b])) & ~(kept[a] & kept[b])
    mid[a] = np.where(out, local[a] + 1, big)
    first = np.minimum(first, np.minimum.reduceat(mid, strands.offsets[:-1]))
    return strands.truncated(np.minimum(first, strands.counts))


#: A vertex pulled over the bust keeps this far (world) in front of its surface.
PULL_CLEARANCE = 0.002


def _pull_in(strands: Strands, near, gaps, bust_z, box: Box, outside, pull: float):
    """Strands whose vertices ``outside`` (N,) bool that lie at most ``pull`` pixels from the
    mask ``near`` (S, S), and not in its ``gaps``, are moved in x and y into the nearest pixel
    of it (just inside its edge: the least move); the others stay. A move that would put a
    vertex less than :data:`PULL_CLEARANCE` in front of the bust's surface ``bust_z`` (S, S)
    (the highest of the pixel and its 8 neighbours: it could land in the head) is not made.
    returns : (the strands, the moved vertices (M,) int64)"""
    s = near.shape[0]
    p = strands.points.astype(np.float64)
    uv = box.world_to_pixel(p, s)
    c = np.floor(uv).astype(np.int64)
    sel = np.flatnonzero(outside & np.all((c >= 0) & (c < s), axis=1))
    if sel.size == 0 or not near.any():
        return strands, sel[:0]
    dist, (iv, iu) = distance_transform_edt(~near, return_indices=True)
    cu, cv = c[sel, 0], c[sel, 1]
    sel_ok = (dist[cv, cu] <= pull) & ~gaps[cv, cu]
    sel, cu, cv = sel[sel_ok], cu[sel_ok], cv[sel_ok]
    if sel.size == 0:
        return strands, sel
    tu, tv = iu[cv, cu], iv[cv, cu]
    top = maximum_filter(bust_z, size=3, mode="nearest")  # -inf where there is no bust
    clear = p[sel, 2] >= top[tv, tu] + PULL_CLEARANCE
    sel, tu, tv = sel[clear], tu[clear], tv[clear]
    if sel.size == 0:
        return strands, sel
    inset = 0.02
    u = np.clip(uv[sel, 0], tu + inset, tu + 1 - inset)
    v = np.clip(uv[sel, 1], tv + inset, tv + 1 - inset)
    p[sel, :2] = box.pixel_to_world_xy(np.column_stack([u, v]), s)
    return strands.with_points(p.astype(strands.points.dtype)), sel
