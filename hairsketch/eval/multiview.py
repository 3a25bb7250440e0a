"""The multi-view acceptance scenario: build from the front, lengthen the hair from the side.

:func:`longer_from_the_side` runs it as a real session (``sketch``,
``build``, ``view``, ``sketch``, ``edit``) with the shipped networks:

1. build from a front sketch;
2. turn the bust to the side (yaw 90 degrees);
3. sketch there: the current hair's outline in that view (what the app
   starts a new view's mask from, :func:`~hairsketch.pipeline.hair_outline`;
   an Update takes the mask as the outline in full), with its part
   behind the head lengthened by ``extra`` pixels, and a few strokes running
   down into the new part;
4. update (V2VNet).

Figures (128 px views, hair drawn with no occlusion):

* ``side_coverage_before`` / ``_after``: the fraction of the added region
  (the new mask minus the old silhouette) that the hair covers in the side
  view, before and after the update;
* ``side_bottom_before`` / ``_after``: the mean lowest hair row of the
  columns behind the head, in pixels (larger is lower: longer hair);
* ``front_kept``: the fraction of the front-view hair mask before the
  update that hair still covers after it (what the front showed stays);
* ``front_angle``: the mean angle between the front-view orientation maps
  over the pixels both masks share, degrees;
* ``front_iou``: the front-view hair masks before and after. Hair lengthened
  behind the head also shows from the front, below the old hairline at the
  sides, so this one falls by the added length.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.frame import FULL, IMAGE_SIZE, View
from hairsketch.core.raster import hair_maps
from hairsketch.core.sketch import Sketch, mask_to_polygons
from hairsketch.core.strands import Strands
from hairsketch.eval.pipeline import compare_maps
from hairsketch.pipeline import hair_outline
from hairsketch.session.session import Session

__all__ = ["longer_from_the_side", "lengthened_sketch"]


def _maps(strands: Strands, view: View):
    return hair_maps(strands.rotated(view), IMAGE_SIZE, FULL)


def _back_columns(view: View) -> np.ndarray:
    """(S,) bool: the image columns behind the head's centre in ``view``."""
    face = view.apply_dirs(np.array([[0.0, 0.0, 1.0]]))[0]  # where the face points, world x
    centre = FULL.world_to_pixel(view.apply(FULL.center[None]))[0, 0]
    u = np.arange(IMAGE_SIZE) + 0.5
    return (u - centre) * np.sign(face[0] or 1.0) < 0


def lengthened_sketch(silhouette: np.ndarray, view: View, extra: int, strokes: int = 5) -> Sketch:
    """The silhouette (S, S) with each back column extended ``extra`` pixels down, and
    ``strokes`` root-to-tip strokes running down into the extension."""
    s = silhouette.shape[0]
    back = _back_columns(view) & silhouette.any(0)
    rows = np.arange(s)[:, None]
    bottom = np.where(silhouette, rows, -1).max(0)
    grown = silhouette | (back & (rows > bottom) & (rows <= bottom + extra))
    cols = np.flatnonzero(back)
    lines = []
    for c in cols[np.linspace(0, len(cols) - 1, strokes + 2)[1:-1].round().astype(int)]:
        top = int(np.flatnonzero(silhouette[:, c]).min())
        start = max(top, int(bottom[c]) - 25)
        lines.append(np.array([[c + 0.5, start + 0.5], [c + 0.5, bottom[c] + extra - 1.5]]))
    return Sketch((s, s), view, mask_to_polygons(grown), tuple(lines))


def longer_from_the_side(front: Sketch, extra: int = 20, roots: int = 4000, v2v: str = "v2v") -> dict:
    """Run the scenario (module doc) with the V2VNet weights ``v2v``; returns the figures
    plus ``"session"``, the side ``"sketch"`` and the ``"before"`` / ``"after"`` strands."""
    side = View(90.0)
    s = Session()
    s.do("sketch", {"sketch": front.to_dict()})
    s.do("build", {"roots": roots})
    before = s.state.strands
    s.do("view", side.to_dict())
    silhouette = hair_outline(before, side)
    sketch = lengthened_sketch(silhouette, side, extra)
    s.do("sketch", {"sketch": sketch.to_dict()})
    s.do("edit", {"roots": roots, **({} if v2v == "v2v" else {"v2v": str(v2v)})})
    after = s.state.strands
    _, drawn = sketch.rasterize(IMAGE_SIZE)
    added = drawn & ~silhouette
    back = _back_columns(side)
    rows = np.arange(IMAGE_SIZE)[:, None]
    out: dict = {"session": s, "before": before, "after": after, "sketch": sketch}
    for name, hair in (("before", before), ("after", after)):
        m = np.asarray(_maps(hair, side).mask)
        out[f"side_coverage_{name}"] = float((m & added).sum() / max(added.sum(), 1))
        low = np.where(m, rows, -1).max(0)[back & m.any(0)]
        out[f"side_bottom_{name}"] = float(low.mean()) if len(low) else 0.0
    f0, f1 = _maps(before, View()), _maps(after, View())
    front = compare_maps(f1, f0)
    out["front_iou"], out["front_angle"] = front["iou"], front["angle"]
    out["front_kept"] = float((f0.mask & f1.mask).sum() / max(int(f0.mask.sum()), 1))
    return out
