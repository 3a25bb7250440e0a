"""Does a foreign strand file or field lie in our frame? A check that warns, and a fit by bounding box.

Hair from another project may sit in another frame (centimetres, Z up, an
origin at the feet): it then renders a bald bust, voxelizes to no cells and
grows nothing, all without an error. :func:`strand_frame_problems` and
:func:`field_frame_problems` say so, with what was found:

- strands: the share of points inside the volume box (warned below
  ``MIN_INSIDE``), and the median distance of the roots from the bust
  surface (warned above ``MAX_ROOT_DISTANCE`` world units);
- a field: no occupied cell at all, or most occupied cells farther than
  ``MAX_ROOT_DISTANCE`` from the bust.

:func:`fit_to_frame` moves and scales strands uniformly so that the
bounding box of their roots matches that of the bust's scalp roots: the
larger horizontal side (x or z) the same, the top centre at the scalp's top
centre. It cannot undo a rotation (an up axis other than Y): convert that
first.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.frame import FULL, Box
from hairsketch.core.strands import Strands

__all__ = ["strand_frame_problems", "field_frame_problems", "fit_to_frame", "MIN_INSIDE", "MAX_ROOT_DISTANCE"]

MIN_INSIDE = 0.5  #: share of the points that should lie in the volume box
MAX_ROOT_DISTANCE = 0.05  #: world units (4 cm): the median root distance from the bust above which we warn
_SAMPLE = 20000  #: points looked at (a sample of big files)


def _bbox_text(lo: np.ndarray, hi: np.ndarray) -> str:
    return "x {:.3g}..{:.3g}, y {:.3g}..{:.3g}, z {:.3g}..{:.3g}".format(*np.stack([lo, hi], 1).ravel())


def strand_frame_problems(strands: Strands, bust=None, box: Box = FULL) -> list[str]:
    """Sentences for the user when ``strands`` lie mostly outside ``box`` or off the scalp (else [])."""
    if len(strands) == 0:
        return []
    from hairsketch.core.bust import Bust

    bust = bust or Bust.default()
    pts = strands.points
    step = max(1, len(pts) // _SAMPLE)
    sample = pts[::step].astype(np.float64)
    inside = float(box.contains(sample).mean())
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    out = []
    where = f"their bounding box is {_bbox_text(lo, hi)}; the volume box is {_bbox_text(box.lo, box.hi)}"
    if inside < MIN_INSIDE:
        out.append(f"{100 * (1 - inside):.0f}% of the points lie outside the volume box ({where})")
    roots = strands.roots[:: max(1, len(strands) // _SAMPLE)]
    dist = float(np.median(np.abs(bust.sdf(roots))))
    if dist > MAX_ROOT_DISTANCE:
        out.append(
            f"the roots lie {dist:.3g} world units ({dist * 82:.3g} cm) from the scalp (median; "
            f"expected under {MAX_ROOT_DISTANCE:g}); {where}"
        )
    if out:
        out.append("another project's frame? --fit aligns the strands to the bust by bounding box")
    return out


def field_frame_problems(occupancy: np.ndarray, box: Box, bust=None) -> list[str]:
    """Sentences when a field's occupied cells (D, H, W) bool are none or mostly off the bust."""
    n = int(occupancy.sum())
    if n == 0:
        return ["the field has no occupied cell (|v|^2 >= 0.5 nowhere): nothing to grow or draw"]
    from hairsketch.core.bust import Bust

    bust = bust or Bust.default()
    cells = np.argwhere(occupancy)[:: max(1, n // _SAMPLE)].astype(np.float64)
    world = box.grid_to_world(cells)
    near = float((np.abs(bust.sdf(world)) <= 4 * MAX_ROOT_DISTANCE).mean())
    if near < MIN_INSIDE:
        lo, hi = world.min(axis=0), world.max(axis=0)
        return [
            f"{100 * (1 - near):.0f}% of the field's {n} occupied cells lie over "
            f"{4 * MAX_ROOT_DISTANCE:g} world units from the bust (occupied box {_bbox_text(lo, hi)}): "
            "another project's frame?"
        ]
    return []


def fit_to_frame(strands: Strands, bust=None) -> Strands:
    """``strands`` scaled and moved uniformly so that their bounding box sits on the bust (module doc)."""
    from hairsketch.core.bust import Bust

    if len(strands) == 0:
        return strands
    bust = bust or Bust.default()
    scalp, _ = bust.scalp_roots(2000, 0)
    roots = strands.roots.astype(np.float64)
    lo, hi = roots.min(axis=0), roots.max(axis=0)
    s_lo, s_hi = scalp.min(axis=0), scalp.max(axis=0)
    span = max(float(hi[0] - lo[0]), float(hi[2] - lo[2]))
    if span <= 1e-12:  # all roots at one point: use the whole hair's box
        p = strands.points.astype(np.float64)
        lo, hi = p.min(axis=0), p.max(axis=0)
        span = max(float(hi[0] - lo[0]), float(hi[2] - lo[2]), 1e-12)
    scale = max(float(s_hi[0] - s_lo[0]), float(s_hi[2] - s_lo[2])) / span
    top = np.array([(lo[0] + hi[0]) / 2, hi[1], (lo[2] + hi[2]) / 2])
    target = np.array([(s_lo[0] + s_hi[0]) / 2, s_hi[1], (s_lo[2] + s_hi[2]) / 2])
    moved = ((strands.points.astype(np.float64) - top) * scale + target).astype(np.float32)
    return Strands(moved, strands.offsets, strands.colors, strands.widths * np.float32(scale))
