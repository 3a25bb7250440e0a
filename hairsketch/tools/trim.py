"""Mask trim: the hair cut back to a smaller 2D mask, as when the user subtracts from its silhouette.

Each strand is projected into the mask's image (a vertex is inside when the
mask holds the pixel it falls in; outside the image is outside). It keeps its
vertices up to the first one outside and ends at the crossing of that segment
with the mask edge, found by bisection on the segment (``ITERATIONS`` halvings:
the end point is the last inside sample, then ``BACKOFF`` pixels further in,
so that its float32 position still projects inside: no kept vertex is outside). A strand whose root is
outside is removed, as is one left with fewer than 2 vertices; roots never
move. The result is recorded like a cut (:class:`~hairsketch.tools.cut.CutResult`,
replayed by :func:`~hairsketch.tools.cut.apply_cut`).

Trimming can only remove hair: a new mask that covers a pixel the hair's own
silhouette does not needs new strands, which is the multi-view Update
(V2VNet), not a trim; :func:`check_mask_change` says so instead of faking it.

The lasso form (:func:`trim_by_lasso`) subtracts polygons from the hair's
silhouette in the view. Every vertex and every segment between two vertices
lies in that silhouette (it is the pixels the strands pass through), so the
trim against ``silhouette - lasso`` equals the trim against the lasso's
complement, which is what it uses (the silhouette itself is only rasterized
to check an ``add``).
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.frame import View
from hairsketch.core.sketch import fill_polygons
from hairsketch.core.strands import Strands
from hairsketch.tools.cut import MIN_PIECE, CutResult, apply_cut, check_polyline
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import check_image_size, mask_lookup, project_points

__all__ = [
    "ITERATIONS",
    "BACKOFF",
    "TrimResult",
    "trim_strands",
    "check_mask_change",
    "hair_silhouette",
    "trim_by_lasso",
    "lasso_mask",
]

#: Bisection steps on a crossed segment.
ITERATIONS = 16
#: The end point stays this many pixels inside the mask edge (float32 rounding of the 3D point).
BACKOFF = 1e-3

TrimResult = CutResult


def _check_mask(mask, tool: str) -> np.ndarray:
    m = np.asarray(mask)
    if m.ndim != 2 or m.size == 0:
        raise ToolError(f"{tool}: the mask must be a 2D image (H, W), got shape {m.shape}")
    return m.astype(bool, copy=False)


def trim_strands(strands: Strands, mask, view: View, *, off_image: bool = False) -> TrimResult:
    """Cut each strand at its first vertex outside ``mask``, at the mask edge.

    strands : the hair, world frame
    mask : (H, W) bool, the new mask in ``view``'s image of ``(W, H)`` pixels
    off_image : whether points beyond the image's edges count as inside (the lasso form)
    returns : :class:`TrimResult` (``n_cut`` counts the strands that lost a vertex)
    """
    mask = _check_mask(mask, "trim")
    h, w = mask.shape
    if len(strands) == 0:
        raise ToolError("trim: there is no hair to trim")
    xy, _ = project_points(strands.points, view, (w, h), with_depth=False)
    outside = ~mask_lookup(mask, xy, off_image)
    # the first outside vertex of each strand (its count when none)
    big = np.iinfo(np.int64).max
    idx = np.where(outside, np.arange(strands.n_points), big)
    first = np.minimum.reduceat(idx, strands.offsets[:-1]) if strands.n_points else np.zeros(0, np.int64)
    hit = first != big
    keep = strands.counts.copy()
    keep[hit] = first[hit] - strands.offsets[:-1][hit]
    # bisection on the segment (last inside vertex -> first outside vertex)
    s = np.flatnonzero(hit & (keep >= 1))
    a = strands.offsets[s] + keep[s] - 1
    lo, hi = np.zeros(len(s)), np.ones(len(s))
    p0, d = xy[a], xy[a + 1] - xy[a]
    for _ in range(ITERATIONS):
        mid = 0.5 * (lo + hi)
        ins = mask_lookup(mask, p0 + mid[:, None] * d, off_image)
        lo = np.where(ins, mid, lo)
        hi = np.where(ins, hi, mid)
    # back off BACKOFF pixels from the edge so the float32 end point still falls inside
    seg_px = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
    lo = np.maximum(lo - BACKOFF / seg_px, 0.0)
    p3 = strands.points[a].astype(np.float64)
    end = (p3 + lo[:, None] * (strands.points[a + 1].astype(np.float64) - p3)).astype(np.float32)
    lo[~mask_lookup(mask, project_points(end, view, (w, h), with_depth=False)[0], off_image)] = 0.0
    ends = lo * strands.segment_lengths[a] > MIN_PIECE
    cut_index, cut_t = s[ends], lo[ends]
    out = apply_cut(strands, keep, cut_index, cut_t)
    return TrimResult(out, int(hit.sum()), len(strands) - len(out), keep, cut_index, cut_t)


def check_mask_change(old_mask, new_mask) -> None:
    """:class:`ToolError` when ``new_mask`` (H, W) covers a pixel ``old_mask`` does not."""
    old, new = _check_mask(old_mask, "trim"), _check_mask(new_mask, "trim")
    if old.shape != new.shape:
        raise ToolError(f"trim: the new mask is {new.shape[::-1]} pixels, the old one {old.shape[::-1]}")
    grown = int(np.count_nonzero(new & ~old))
    if grown:
        raise ToolError(
            f"trim: the new mask adds {grown} pixels to the hair; enlarging the mask needs an Update "
            "(V2VNet): sketch the new silhouette in this view and run edit"
        )


def hair_silhouette(strands: Strands, view: View, image_size) -> np.ndarray:
    """(H, W) bool: the pixels the hair passes through in the view, and those its vertices fall in.

    A square image only (the strand rasterizer's); :class:`ToolError` otherwise.
    """
    from hairsketch.core.raster import strand_mask

    w, h = check_image_size(image_size, "trim")
    if w != h:
        raise ToolError(f"trim: the hair's silhouette needs a square image, got {w} x {h}")
    mask = np.array(strand_mask(strands.rotated(view), w))
    xy, _ = project_points(strands.points, view, (w, h), with_depth=False)
    c = np.floor(xy).astype(np.int64)
    ok = np.all((c >= 0) & (c < w), axis=1)
    mask[c[ok, 1], c[ok, 0]] = True
    return mask


def lasso_mask(lasso, image_size, tool: str = "trim") -> np.ndarray:
    """(H, W) bool union of one polygon (K, 2) or a list of polygons, filled at pixel centres."""
    w, h = check_image_size(image_size, tool)
    polys = _polygons(lasso, tool)
    return fill_polygons(polys, (h, w))


def _polygons(lasso, tool: str) -> list[np.ndarray]:
    try:
        arr = np.asarray(lasso, dtype=np.float64)
        one = arr.ndim == 2
    except (TypeError, ValueError):
        one = False  # ragged: a list of polygons
    items = [lasso] if one else list(lasso)
    if not items:
        raise ToolError(f"{tool}: the lasso is empty")
    return [check_polyline(p, tool, "lasso", min_points=3) for p in items]


def trim_by_lasso(strands: Strands, lasso, view: View, image_size, mode: str = "subtract") -> TrimResult:
    """Subtract the lasso's polygons from the hair's silhouette and trim (see the module doc).

    mode : "subtract"; "add" checks the enlarged mask and raises the Update message
    """
    fill = lasso_mask(lasso, image_size)
    if mode == "add":
        if len(strands) == 0:
            raise ToolError("trim: there is no hair yet; build from a sketch first")
        sil = hair_silhouette(strands, view, image_size)
        check_mask_change(sil, sil | fill)
        raise ToolError("trim: the lasso adds nothing outside the hair's silhouette; nothing to trim")
    if mode != "subtract":
        raise ToolError(f"trim: mode must be 'subtract' or 'add', got {mode!r}")
    if not fill.any():
        raise ToolError("trim: the lasso covers no pixel")
    res = trim_strands(strands, ~fill, view, off_image=True)
    if res.n_cut == 0:
        raise ToolError("trim: the lasso removes no hair (no vertex inside it)")
    return res
