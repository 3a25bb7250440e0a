"""What a user sees of a build from every side: the all-views metrics (issue 18).

Pure functions over hair masks and maps (the z-buffered rasterizer's
:class:`~hairsketch.core.raster.HairMaps`, 128 px unless said), strands and
the bust. :func:`score_build` puts them together for one build against its
true hair; ``hairsketch eval pipeline --all-views`` runs it over a dataset.

* **bare scalp** (:func:`bare_scalp`): of the scalp pixels (the bust's
  surface that the hairline rule calls scalp, as seen in the view) that the
  *true* hair covers, the fraction the built hair leaves bare. A bald style
  is not penalised: where the truth shows scalp, nothing is counted.
* **see-through** (:func:`see_through`): the fraction of the built hair's
  silhouette that is a gap (:func:`gap_pixels`): background enclosed by the
  hair and the bust (a hole), or a thin run, at most ``max_gap`` px across,
  of non-hair between two hair pixels (a slit, whatever shows through it),
  or of background between hair and the bust (the slit between side hair and
  the neck). Only gaps where the true hair has hair count, so the holes a
  style really has (the ear in a side view, a parting) do not.
* **thin hair** (:func:`thin_hair`): the fraction of the built hair's
  interior (its mask less a pixel's rim) that at most ``THIN`` strands cross
  (:func:`~hairsketch.core.raster.strand_counts`, in front of the bust): hair
  that shows its strands one by one, as strings, where a lock should be
  solid. Read it against the truth's (``thin_true``), whose flyaways and
  partings count too.
* **hem steps** (:func:`hem_steps`): the lowest hair edge per image column
  (:func:`hem_profile_strands`, no occluder, 256 px), less its local quadratic fit
  over ``window`` voxels: the mean absolute residual in voxels, each
  column's clipped at one voxel (so a silhouette's own jumps count no more
  than a step). A sloping hem cut at voxel boundaries is a staircase, 0.1
  to 0.25 by its slope; a smooth hem is near 0, one with random tip lengths
  up to a voxel about 0.04. Read it against the truth's: curls and clumps
  roughen a true hem too.
* **tip lock** (:func:`tip_lock`): how strongly the strand tips' heights, in
  the build's own view frame (its field's grid), sit on the voxel rows:
  ``|mean exp(2 pi i y / cell)|``, 1 when every tip ends on a voxel boundary
  (the cause of stair-stepped hems), about ``1 / sqrt(tips)`` for tips at
  any height (true hair: about 0.01).
* **curvature ratio** (:func:`curvature_ratio`): mean turning angle per unit
  length of the grown strands over the true strands', both resampled at one
  cell of the full box (as ``eval growth``).
* **stroke agreement** (:func:`stroke_angle`): the mean angle between the
  sketch's strokes and a built map (S2ONet's, the field's front layer, the
  grown strands' render) over the stroke pixels, degrees; 90 where the map
  is empty, 180 for a stroke the build reversed.
* **angle, IoU** in each view: :func:`~hairsketch.eval.pipeline.compare_maps`.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.signal import savgol_filter

from hairsketch.core.frame import FULL, IMAGE_SIZE, Box, View, box_for_grid
from hairsketch.core.gaps import MAX_GAP, gap_pixels
from hairsketch.core.metrics import angle_deg, mask_iou
from hairsketch.core.raster import hair_maps, strand_counts
from hairsketch.core.strands import Strands, resample_spacing
from hairsketch.eval.pipeline import compare_maps

__all__ = [
    "HEM_SIZE",
    "MAX_GAP",
    "VIEWS",
    "ViewImages",
    "bare_scalp",
    "curvature_ratio",
    "gap_pixels",
    "hem_profile",
    "hem_profile_strands",
    "hem_steps",
    "mean_curvature",
    "render_views",
    "scalp_pixels",
    "score_build",
    "see_through",
    "stroke_angle",
    "thin_hair",
    "thin_pixels",
    "tip_lock",
]

#: The views every build is judged in, world frame.
VIEWS = {"front": View(), "side": View(90.0, 0.0, 0.0), "back": View(180.0, 0.0, 0.0)}
#: Image side of the hem profiles (four pixels to a voxel of the half box).
HEM_SIZE = 256
#: A hair pixel crossed by at most this many strands counts as thin (:func:`thin_hair`).
THIN = 3


def scalp_pixels(bust, view: View, size: int = IMAGE_SIZE, box: Box = FULL) -> tuple[np.ndarray, np.ndarray]:
    """The bust as seen in ``view``: (bust (S, S) bool, scalp (S, S) bool, the visible bust
    surface that :meth:`~hairsketch.core.bust.Bust.is_scalp` calls scalp)."""
    z = bust.front_z(view, size, box)
    hit = np.isfinite(z)
    scalp = np.zeros(z.shape, bool)
    if hit.any():
        xy = box.pixel_centers(size)[hit]
        scalp[hit] = bust.is_scalp(view.unapply(np.column_stack([xy, z[hit]]), box))
    return hit, scalp


def bare_scalp(hair: np.ndarray, true_hair: np.ndarray, scalp: np.ndarray) -> float:
    """hair, true_hair, scalp : (S, S) bool -> the fraction of the scalp pixels the true hair
    covers that ``hair`` leaves bare; NaN where the true hair covers no scalp pixel."""
    want = np.asarray(scalp, bool) & np.asarray(true_hair, bool)
    n = int(want.sum())
    return float((want & ~np.asarray(hair, bool)).sum() / n) if n else float("nan")


def see_through(
    hair: np.ndarray, bust: np.ndarray, where: np.ndarray | None = None, max_gap: int = MAX_GAP
) -> float:
    """hair, bust, where : (S, S) bool -> the fraction of the hair's silhouette (hair and its
    gaps) that is a gap (:func:`gap_pixels`), counting only gaps in ``where`` (the true hair)."""
    gaps = gap_pixels(hair, bust, max_gap)
    if where is not None:
        gaps &= np.asarray(where, bool)
    n = int((np.asarray(hair, bool) | gaps).sum())
    return float(gaps.sum() / n) if n else 0.0


def thin_pixels(counts: np.ndarray, hair: np.ndarray, thin: int = THIN) -> np.ndarray:
    """counts : (S, S) strands per pixel (:func:`~hairsketch.core.raster.strand_counts`), hair :
    (S, S) bool -> (S, S) bool the pixels of the hair's interior (less a pixel's rim) that at
    most ``thin`` strands cross."""
    return ndimage.binary_erosion(np.asarray(hair, bool)) & (np.asarray(counts) <= thin)


def thin_hair(counts: np.ndarray, hair: np.ndarray, thin: int = THIN) -> float:
    """The fraction of the hair's interior that is :func:`thin_pixels`; NaN without an interior."""
    n = int(ndimage.binary_erosion(np.asarray(hair, bool)).sum())
    return float(thin_pixels(counts, hair, thin).sum() / n) if n else float("nan")


def hem_profile(mask: np.ndarray) -> np.ndarray:
    """mask : (S, S) bool, row 0 at the top -> (S,) float64 the lowest hair row of each
    column, NaN where the column has no hair."""
    m = np.asarray(mask, bool)
    low = m.shape[0] - 1 - np.argmax(m[::-1], axis=0)
    return np.where(m.any(0), low, np.nan).astype(np.float64)


def hem_profile_strands(strands: Strands, size: int = HEM_SIZE, box: Box = FULL) -> np.ndarray:
    """strands : already rotated into the view -> (size,) float64 the lowest point of the hair
    in each image column, in (sub-)pixels down from the top, NaN where no strand passes;
    segments are sampled every half pixel (the same profile as :func:`hem_profile` of the
    strands' mask, without its pixel rounding)."""
    prof = np.full(size, -np.inf)
    if strands.n_points < 2 or not strands.segment_mask.any():
        return np.full(size, np.nan)
    a, b = (box.world_to_pixel(p.astype(np.float64), size) for p in strands.segments)
    ends = np.concatenate([a, b[-1:]])
    col = np.clip(np.floor(ends[:, 0]), -1, size).astype(np.int64) + 1
    low = np.full(size + 2, -np.inf)
    np.maximum.at(low, col, ends[:, 1])  # the vertices' profile: a lower bound
    # a segment spanning at most 8 columns can lower the profile only where it ends below
    # the vertices' profile somewhere within 8 columns of its start
    reach = ndimage.minimum_filter1d(low, 17, mode="nearest")
    ca = np.clip(np.floor(a[:, 0]), -1, size).astype(np.int64) + 1
    span = np.abs(b[:, 0] - a[:, 0])
    keep = (span > 8) | (np.maximum(a[:, 1], b[:, 1]) > reach[ca])
    a, b = a[keep], b[keep]
    n = np.ceil(np.abs(b - a).max(1) * 2.0).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(a)), n)
    t = (np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(np.maximum(n - 1, 1), n)
    uv = a[seg] + (b - a)[seg] * t[:, None]
    c = np.floor(uv[:, 0]).astype(np.int64)
    ok = (c >= 0) & (c < size) & (uv[:, 1] >= 0) & (uv[:, 1] < size)
    np.maximum.at(prof, c[ok], uv[ok, 1])
    inside = (col >= 1) & (col <= size) & (ends[:, 1] >= 0) & (ends[:, 1] < size)
    np.maximum.at(prof, col[inside] - 1, ends[inside, 1])
    return np.where(np.isfinite(prof), prof, np.nan)


def hem_steps(profile: np.ndarray, px_per_voxel: float, window: float = 3.0) -> float:
    """profile : (S,) float (:func:`hem_profile`, pixels) -> the mean absolute residual of the
    profile less its local quadratic fit over ``window`` voxels, in voxels, each column's
    clipped at one voxel; runs of columns shorter than the window are left out (NaN if all)."""
    p = np.asarray(profile, np.float64)
    win = 2 * int(round(window * px_per_voxel / 2)) + 1
    ok = np.isfinite(p)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    res = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a >= win:
            run = p[a:b]
            res.append(np.abs(run - savgol_filter(run, win, 2, mode="interp")))
    if not res:
        return float("nan")
    return float(np.minimum(np.concatenate(res) / px_per_voxel, 1.0).mean())


def tip_lock(strands: Strands, view: View = View(), cell: float = FULL.cell * 2, box: Box = FULL) -> float:
    """strands : world frame -> the concentration (0..1) of the tips' heights in ``view``'s
    frame on the rows ``box.origin[1] + k * cell`` (module doc); NaN without strands."""
    if len(strands) == 0:
        return float("nan")
    y = view.apply(strands.tips.astype(np.float64), box)[:, 1]
    return float(np.abs(np.exp(2j * np.pi * (y - box.origin[1]) / cell).mean()))


def mean_curvature(strands: Strands, spacing: float = FULL.cell, max_strands: int = 2000, seed: int = 0):
    """Mean turning angle per unit length over the interior vertices of (at most
    ``max_strands`` random) strands resampled every ``spacing``; 0 when there are none."""
    if len(strands) > max_strands:
        pick = np.sort(np.random.default_rng(seed).choice(len(strands), max_strands, replace=False))
        strands = strands.subset(pick)
    s = resample_spacing(strands, spacing)
    if s.n_points == 0:
        return 0.0
    interior = np.ones(s.n_points, bool)
    interior[s.offsets[:-1]] = False
    interior[s.offsets[1:] - 1] = False
    return float(s.curvature[interior].mean()) if interior.any() else 0.0


def curvature_ratio(grown: Strands, true: Strands, spacing: float = FULL.cell) -> float:
    """:func:`mean_curvature` of ``grown`` over that of ``true``; NaN when the truth is straight."""
    t = mean_curvature(true, spacing)
    return mean_curvature(grown, spacing) / t if t > 0 else float("nan")


def stroke_angle(sketch_map: np.ndarray, built_map: np.ndarray, where: np.ndarray | None = None) -> float:
    """sketch_map, built_map : (2, S, S) -> the mean angle (degrees) between them over the
    stroke pixels (nonzero in ``sketch_map``), only those in ``where`` (S, S) bool when given;
    NaN without such pixels."""
    strokes = np.any(np.asarray(sketch_map) != 0, axis=0)
    if where is not None:
        strokes &= np.asarray(where, bool)
    return float(angle_deg(sketch_map, built_map, 0)[strokes].mean()) if strokes.any() else float("nan")


class ViewImages:
    """What one view shows of some strands: ``maps`` (HairMaps, 128 px, the bust occluding),
    ``counts`` (:func:`~hairsketch.core.raster.strand_counts` of them, likewise), ``thin``
    (:func:`thin_hair`) and ``hem`` (:func:`hem_profile_strands` at :data:`HEM_SIZE`, no
    occluder)."""

    def __init__(self, strands: Strands, bust, view: View):
        rotated = strands.rotated(view)
        occ = bust.front_z(view, IMAGE_SIZE)
        self.maps = hair_maps(rotated, IMAGE_SIZE, FULL, occ)
        self.counts = strand_counts(rotated, IMAGE_SIZE, FULL, occ)
        self.thin = thin_hair(self.counts, self.maps.mask)
        self.hem = hem_profile_strands(rotated, HEM_SIZE, FULL)


def render_views(strands: Strands, bust, views: dict[str, View] = VIEWS) -> dict[str, ViewImages]:
    return {name: ViewImages(strands, bust, v) for name, v in views.items()}


def score_build(built, true: Strands, bust, true_views: dict[str, ViewImages] | None = None) -> dict:
    """All the figures of one build (a :class:`~hairsketch.pipeline.SingleView`) against its
    true strands: ``"VIEW|METRIC"`` for VIEW in :data:`VIEWS` and ``input`` (the sketch's view)
    and METRIC in angle, iou, bare_scalp, see_through, hem_steps, hem_steps_true; and
    ``curvature_ratio``, ``tip_lock``, ``tip_lock_true``, ``input|iou_drawn`` (against the
    sketch's mask), ``input|iou_sketch`` (the sketch's mask itself against the true hair: what
    following the outline exactly would score) and ``stroke|map``, ``stroke|field``,
    ``stroke|strands``, ``stroke|strands_drawn``
    (the strokes inside the drawn outline only), ``stroke|true_drawn`` (the true hair's own
    render there: what a build that matched the truth would score) and ``stroke|outside`` (the
    fraction of stroke pixels outside it).
    ``true_views``: :func:`render_views` of ``true`` (computed when None)."""
    from hairsketch.pipeline import current_maps

    true_views = true_views if true_views is not None else render_views(true, bust)
    px = FULL.shape[0] * FULL.cell / HEM_SIZE
    ppv = box_for_grid(built.field.shape[1:]).cell / px
    row: dict[str, float] = {}
    got = render_views(built.strands, bust)
    for name, view in VIEWS.items():
        g, t = got[name], true_views[name]
        body, scalp = scalp_pixels(bust, view)
        row.update({f"{name}|{k}": v for k, v in compare_maps(g.maps, t.maps).items()})
        row[f"{name}|bare_scalp"] = bare_scalp(g.maps.mask, t.maps.mask, scalp)
        row[f"{name}|see_through"] = see_through(g.maps.mask, body, where=t.maps.mask)
        row[f"{name}|thin"], row[f"{name}|thin_true"] = g.thin, t.thin
        row[f"{name}|hem_steps"] = hem_steps(g.hem, ppv)
        row[f"{name}|hem_steps_true"] = hem_steps(t.hem, ppv)
    occ = bust.front_z(built.view, IMAGE_SIZE)
    mine = hair_maps(built.strands.rotated(built.view), IMAGE_SIZE, FULL, occ)
    theirs = hair_maps(true.rotated(built.view), IMAGE_SIZE, FULL, occ)
    row.update({f"input|{k}": v for k, v in compare_maps(mine, theirs).items()})
    drawn = np.asarray(built.mask, bool)
    row["input|iou_drawn"] = mask_iou(mine.mask, drawn)
    row["input|iou_sketch"] = mask_iou(theirs.mask, drawn)
    row["stroke|map"] = stroke_angle(built.sketch_map, built.orientation)
    row["stroke|field"] = stroke_angle(built.sketch_map, current_maps(built.field, IMAGE_SIZE)[0])
    row["stroke|strands"] = stroke_angle(built.sketch_map, mine.orientation)
    # a hand's strokes overshoot its outline (the build keeps to the outline): those inside it
    row["stroke|strands_drawn"] = stroke_angle(built.sketch_map, mine.orientation, drawn)
    # what the true hair itself scores there: a hand's strokes follow the hair's flow, not its curls
    row["stroke|true_drawn"] = stroke_angle(built.sketch_map, theirs.orientation, drawn)
    strokes = np.any(np.asarray(built.sketch_map) != 0, axis=0)
    row["stroke|outside"] = float((strokes & ~drawn).sum() / strokes.sum()) if strokes.any() else float("nan")
    cell = box_for_grid(built.field.shape[1:]).cell
    row["tip_lock"] = tip_lock(built.strands, built.view, cell)
    row["tip_lock_true"] = tip_lock(true, built.view, cell)
    row["curvature_ratio"] = curvature_ratio(built.strands, true)
    return row
