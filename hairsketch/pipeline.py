"""The single-view pipeline as one call: sketch -> S2ONet -> O2VNet (+ bust depth) -> strands.

``build_single_view(sketch)`` rasterizes the sketch in its view, runs the
shipped networks and grows strands from the scalp. The field is predicted
in the sketch's view (the networks are trained on views), so strands grow
in that frame around the bust seen in the view (:class:`ViewedBust`) and
are rotated back to the world frame at the end.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, IMAGE_SIZE, View
from hairsketch.core.sketch import Sketch
from hairsketch.models.inference import load_generator, orientation_to_field, sketch_to_orientation
from hairsketch.strands.growth import GrowthConfig, grow_strands
from hairsketch.strands.strands import Strands

__all__ = ["BuildError", "SingleView", "ViewedBust", "build_from_maps", "build_single_view"]


class BuildError(ValueError):
    """A sketch the pipeline cannot build from (for example, no hair mask)."""


class ViewedBust:
    """A bust as seen in ``view``: the same surface, its points rotated into the view's frame.

    Offers what strand growth asks of a bust (``sdf``, ``project_out``,
    ``scalp_roots``); the scalp is the world bust's scalp, rotated.
    """

    def __init__(self, bust: Bust, view: View):
        self.bust, self.view = bust, view

    def __hash__(self) -> int:
        return hash((id(self.bust), self.view))

    def __eq__(self, other) -> bool:
        return isinstance(other, ViewedBust) and other.bust is self.bust and other.view == self.view

    def sdf(self, points: np.ndarray) -> np.ndarray:
        return self.bust.sdf(self.view.unapply(np.asarray(points, np.float64)))

    def project_out(self, points: np.ndarray, offset: float = 0.0, iterations: int = 4) -> np.ndarray:
        world = self.bust.project_out(self.view.unapply(np.asarray(points, np.float64)), offset, iterations)
        return self.view.apply(world)

    def scalp_roots(self, n: int = 10000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        roots, normals = self.bust.scalp_roots(n, seed)
        return (
            self.view.apply(roots.astype(np.float64)).astype(np.float32),
            self.view.apply_dirs(normals).astype(np.float32),
        )


def _bust_in(bust: Bust, view: View):
    return bust if view.is_identity else ViewedBust(bust, view)


@dataclass
class SingleView:
    """Everything a single-view build makes; 2D maps are (C, 128, 128), the field (3, D, H, W)
    in the sketch's view, the strands in the world frame."""

    view: View
    sketch_map: np.ndarray
    mask: np.ndarray
    orientation: np.ndarray
    depth: np.ndarray
    field: np.ndarray
    strands: Strands
    timings: dict[str, float] = field(default_factory=dict)


def build_single_view(
    sketch: Sketch,
    bust: Bust | None = None,
    s2o: str = "s2o",
    o2v: str = "o2v",
    growth: GrowthConfig | None = None,
    progress=None,
) -> SingleView:
    """Sketch in its view -> strands (see the module doc).

    ``s2o`` / ``o2v`` name shipped weights or give paths; ``progress(stage)``
    is called before each stage. Raises :class:`BuildError` for a sketch
    with no mask, and ``WeightsError`` when the weights are missing.
    """
    sketch_map, mask = sketch.rasterize(IMAGE_SIZE)
    return build_from_maps(sketch_map, mask, sketch.view, bust, s2o, o2v, growth, progress)


def build_from_maps(
    sketch_map: np.ndarray,
    mask: np.ndarray,
    view: View = View(),
    bust: Bust | None = None,
    s2o: str = "s2o",
    o2v: str = "o2v",
    growth: GrowthConfig | None = None,
    progress=None,
) -> SingleView:
    """:func:`build_single_view` from a rasterized sketch: map (2, S, S) and mask (S, S)."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        raise BuildError("the sketch has no hair mask: draw the hair contour first")
    bust = bust or Bust.default()
    say = progress or (lambda stage: None)
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    s2o_net, o2v_net = load_generator(s2o), load_generator(o2v)
    size = s2o_net.config.image_size
    if mask.shape != (size, size):
        raise BuildError(
            f"the sketch is {mask.shape[1]} x {mask.shape[0]} pixels; the networks take {size} x {size}"
        )
    t["load"] = time.perf_counter() - t0
    say("S2ONet")
    t0 = time.perf_counter()
    orientation = sketch_to_orientation(s2o_net, sketch_map, mask)
    t["s2o"] = time.perf_counter() - t0
    say("O2VNet")
    t0 = time.perf_counter()
    depth = bust.depth_map(view, size, FULL)
    fld = orientation_to_field(o2v_net, orientation, depth)
    t["o2v"] = time.perf_counter() - t0
    say("growth")
    t0 = time.perf_counter()
    strands = grow_strands(fld, _bust_in(bust, view), growth or GrowthConfig())
    if not view.is_identity:
        strands = strands.with_points(view.unapply(strands.points, FULL))
    t["growth"] = time.perf_counter() - t0
    return SingleView(view, sketch_map, mask, orientation, depth, fld, strands, t)
