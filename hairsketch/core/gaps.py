"""Gaps in a view's hair: the holes and slits through which the background shows.

Pure functions over (S, S) bool masks of what a view shows of the hair and of the bust.
The all-views evaluation counts them as see-through
(:func:`~hairsketch.eval.all_views.see_through`); the contour trim leaves the hair behind
them alone (:func:`~hairsketch.models.contour.trim_to_contour`).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

__all__ = ["MAX_GAP", "gap_pixels"]

#: The widest slit, px at 128 (three voxels of the half box).
MAX_GAP = 6


def _short_runs(open_: np.ndarray, max_len: int, need: np.ndarray | None = None) -> np.ndarray:
    """(S, S) bool: the pixels of ``open_`` in row runs of at most ``max_len`` whose two
    neighbours both lie inside the image (so are not open), one of them in ``need`` if given."""
    h, w = open_.shape
    pad = np.zeros((h, w + 2), np.int8)
    pad[:, 1:-1] = open_
    d = np.diff(pad, axis=1)
    rs, cs = np.nonzero(d == 1)  # run starts (row-major, so paired with the ends below)
    _, ce = np.nonzero(d == -1)  # one past each run's end
    keep = (ce - cs <= max_len) & (cs > 0) & (ce < w)
    if need is not None:
        left, right = need[rs, np.maximum(cs - 1, 0)], need[rs, np.minimum(ce, w - 1)]
        keep &= left | right
    mark = np.zeros((h, w + 1), np.int32)
    np.add.at(mark, (rs[keep], cs[keep]), 1)
    np.add.at(mark, (rs[keep], ce[keep]), -1)
    return np.cumsum(mark, axis=1)[:, :w] > 0


def gap_pixels(hair: np.ndarray, bust: np.ndarray, max_gap: int = MAX_GAP) -> np.ndarray:
    """hair, bust : (S, S) bool (what the view shows of each) -> (S, S) bool gaps in the hair:

    * holes: background enclosed by hair and bust, in regions that touch the hair;
    * slits: row or column runs of at most ``max_gap`` px of non-hair between two hair
      pixels, or of background between hair and hair or bust.
    """
    hair, bust = np.asarray(hair, bool), np.asarray(bust, bool)
    solid = hair | bust
    holes = ndimage.binary_fill_holes(solid) & ~solid
    if holes.any():
        lab, _ = ndimage.label(holes)
        touched = np.unique(lab[ndimage.binary_dilation(hair) & holes])
        holes = np.isin(lab, touched[touched > 0])
    gaps = holes
    for t in (False, True):  # rows, then columns
        h, s = (hair.T, solid.T) if t else (hair, solid)
        g = _short_runs(~h, max_gap) | _short_runs(~s, max_gap, need=h)
        gaps = gaps | (g.T if t else g)
    return gaps
