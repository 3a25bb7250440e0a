"""The pipeline as library calls: a first view, then edits in other views.

``build_single_view(sketch)`` rasterizes the sketch in its view, runs
S2ONet -> O2VNet (+ bust depth) and grows strands from the scalp. The field
is predicted in the sketch's view (the networks are trained on views), so
strands grow in that frame around the bust seen in the view
(:class:`ViewedBust`) and are rotated back to the world frame at the end.

``update_view(strands, sketch)`` is the multi-view step (paper section 4):
the current hair, re-voxelized in the new sketch's view (R(Y): the strands
are rotated, never the grid), the sketch's S2ONet map and the bust depth go
through V2VNet, and strands grow again from the updated field. The new
sketch's mask is the hair's outline in that view, in full (the paper's
"we require users to draw the hair mask in full, even for editing in new
views"; the app starts a new view's mask from the hair's own outline there,
:func:`hair_outline`, for the user to edit): hair the current silhouette
shows outside it goes, and the network sees the current hair in R(Y) only;
the contour (:data:`UPDATE_CONTOUR`) fills only what the outline adds to
the current silhouette. A sketch with strokes and no mask keeps the current silhouette
(:func:`current_maps`) as the outline and restyles the hair inside it.
``outline="add"`` is the older meaning (every session ``edit`` recorded
before the key existed): the mask joins the current silhouette, and outside what it
draws the network is shown the current hair's directions, so a sketch only
adds (and the contour fills nothing). The regrown strands keep the hair's colours
and widths (each takes its nearest old root's: :func:`~hairsketch.core.strands.carry_looks`);
shape edits live on in the field only as far as its voxels hold them (the session's ``edit``
does the cuts, trims and curls again: ``session/carry.py``).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.field import OCCUPIED
from hairsketch.core.frame import FULL, IMAGE_SIZE, Box, View, box_for_grid
from hairsketch.core.sketch import Sketch
from hairsketch.core.strands import Strands, carry_looks
from hairsketch.models.contour import ContourConfig, constrain, trim_to_contour
from hairsketch.models.inference import (
    load_generator,
    raw_field,
    raw_update_field,
    sketch_to_orientation,
    unit_field,
)
from hairsketch.strands.growth import GrowthConfig, grow_strands

__all__ = [
    "BuildError",
    "UPDATE_CONTOUR",
    "SingleView",
    "Update",
    "ViewedBust",
    "build_from_maps",
    "build_from_orientation",
    "build_single_view",
    "current_maps",
    "hair_outline",
    "OUTLINES",
    "update_from_maps",
    "update_view",
]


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

    def sdf_cells(self, box: Box = FULL) -> np.ndarray:
        """(D, H, W) float32 :meth:`sdf` at ``box``'s cell centres (:meth:`Bust.sdf_cells`)."""
        return self.bust.sdf_cells(box, self.view)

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
    contour: ContourConfig | None = ContourConfig(),
) -> SingleView:
    """Sketch in its view -> strands (see the module doc).

    ``s2o`` / ``o2v`` name shipped weights or give paths; ``progress(stage)``
    is called before each stage; ``contour``: how the sketch's mask and map
    constrain the field and strands (:mod:`hairsketch.models.contour`; None:
    the network's field alone). Raises :class:`BuildError` for a sketch with
    no mask, and ``WeightsError`` when the weights are missing.
    """
    sketch_map, mask = sketch.rasterize(IMAGE_SIZE)
    return build_from_maps(sketch_map, mask, sketch.view, bust, s2o, o2v, growth, progress, contour)


def build_from_maps(
    sketch_map: np.ndarray,
    mask: np.ndarray,
    view: View = View(),
    bust: Bust | None = None,
    s2o: str = "s2o",
    o2v: str = "o2v",
    growth: GrowthConfig | None = None,
    progress=None,
    contour: ContourConfig | None = ContourConfig(),
) -> SingleView:
    """:func:`build_single_view` from a rasterized sketch: map (2, S, S) and mask (S, S)."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        raise BuildError("the sketch has no hair mask: draw the hair contour first")
    stage = _Stages(progress)
    with stage("load"):
        s2o_net, _ = _networks(s2o, o2v, mask)
    with stage("s2o", "S2ONet"):
        orientation = sketch_to_orientation(s2o_net, sketch_map, mask)
    strokes = np.any(np.asarray(sketch_map) != 0, axis=0) & mask
    res = build_from_orientation(orientation, mask, view, bust, o2v, growth, progress, contour, strokes)
    res.sketch_map = sketch_map
    inner = res.timings  # its own "load" (O2VNet again, cached) adds to this one's
    res.timings = {**stage.times, **{k: v for k, v in inner.items() if k != "load"}}
    res.timings["load"] += inner.get("load", 0.0)
    return res


def build_from_orientation(
    orientation: np.ndarray,
    mask: np.ndarray,
    view: View = View(),
    bust: Bust | None = None,
    o2v: str = "o2v",
    growth: GrowthConfig | None = None,
    progress=None,
    contour: ContourConfig | None = ContourConfig(),
    strokes: np.ndarray | None = None,
) -> SingleView:
    """The image path (no S2ONet): a dense root-to-tip map (2, S, S), unit on the mask, and
    the mask (S, S) -> O2VNet (+ bust depth) -> contour -> strands. ``sketch_map`` of the
    result is zero. ``strokes`` (S, S) bool, the sketch's stroke pixels: the second pass
    seeds first the hair the view shows under them (:func:`stroke_seeds`)."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        raise BuildError("the hair mask is empty: draw the hair contour first")
    orientation = np.where(mask, np.asarray(orientation, np.float32), 0.0).astype(np.float32)
    bust = bust or Bust.default()
    stage = _Stages(progress)
    with stage("load"):
        o2v_net = load_generator(o2v)
        size = o2v_net.config.image_size
        if mask.shape != (size, size) or orientation.shape != (2, size, size):
            raise BuildError(
                f"the maps are {mask.shape[1]} x {mask.shape[0]} pixels; the networks take {size} x {size}"
            )
    with stage("o2v", "O2VNet"):
        depth = bust.depth_map(view, mask.shape[0], FULL)
        raw = raw_field(o2v_net, orientation, depth)
    with stage("contour"):
        fld, guide = _growth_field(o2v_net, raw, mask, orientation, bust, view, contour)
    with stage("growth", "growth"):
        first = None if strokes is None else stroke_seeds(fld, strokes)
        strands = _grow(fld, bust, view, growth, _trim(mask, contour), first, guide)
    t = stage.times
    return SingleView(view, np.zeros_like(orientation), mask, orientation, depth, fld, strands, t)


class _Stages:
    """Times named stages (``with stage("s2o", "S2ONet"): ...``), telling ``progress`` the
    label of each labelled stage as it starts; ``times`` maps names to seconds."""

    def __init__(self, progress=None):
        self.say = progress or (lambda label: None)
        self.times: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str, label: str | None = None):
        if label:
            self.say(label)
        t0 = time.perf_counter()
        yield
        self.times[name] = time.perf_counter() - t0


def _networks(s2o: str, other: str, mask: np.ndarray):
    """S2ONet and the second network, loaded; the mask must have S2ONet's image size."""
    s2o_net, net = load_generator(s2o), load_generator(other)
    size = s2o_net.config.image_size
    if mask.shape != (size, size):
        raise BuildError(
            f"the sketch is {mask.shape[1]} x {mask.shape[0]} pixels; the networks take {size} x {size}"
        )
    return s2o_net, net


def stroke_seeds(fld: np.ndarray, strokes: np.ndarray) -> np.ndarray:
    """The centres (K, 3) of the front-most valid cells of ``fld`` (3, D, H, W) under the stroke
    pixels ``strokes`` (S, S) bool, in the field's own (view) frame: what the view shows of the
    hair where the user drew its flow, one per column."""
    d, h, w = fld.shape[1:]
    s = strokes.shape[0]
    if s % w or s % h:
        raise ValueError(f"stroke_seeds: image side {s} is not a multiple of the field's {h} x {w}")
    cols = np.asarray(strokes, bool).reshape(h, s // h, w, s // w).any(axis=(1, 3))
    valid = np.einsum("cdhw,cdhw->dhw", fld, fld) >= OCCUPIED
    front = np.where(valid.any(axis=0), d - 1 - np.argmax(valid[::-1], axis=0), -1)
    hh, ww = np.nonzero(cols & (front >= 0))
    return box_for_grid((d, h, w)).grid_to_world(np.stack([front[hh, ww], hh, ww], axis=1).astype(np.float64))


def _growth_field(net, raw: np.ndarray, mask, orientation, bust: Bust, view: View, contour, fill_mask=None):
    """A network's raw field (3, D, H, W, ``view``'s frame) as growth takes it: constrained by the
    ``contour`` of ``mask`` (S, S) and ``orientation`` (2, S, S) in that view (:func:`constrain`,
    its fill in ``fill_mask``'s columns), or, with None, the network's own unit field; and the map
    as growth's guide in the steered cells (:attr:`ContourConfig.detail`; None without)."""
    if contour is None:
        return unit_field(net, raw), None
    front = bust.front_z(view, raw.shape[-1], box_for_grid(raw.shape[1:]))
    c = constrain(raw, net.occupancy, mask, orientation, front, contour, fill_mask)
    guide = c.guide(orientation, mask) if contour.detail and c.steered.any() else None  # none without steer
    return c.field, guide


def _trim(mask: np.ndarray, contour: ContourConfig | None):
    """:func:`_grow`'s ``trim`` for ``mask`` under ``contour`` (None: no trim)."""
    return None if contour is None or not contour.trim else (mask, contour)


def _grow(
    fld: np.ndarray, bust: Bust, view: View, growth: GrowthConfig | None, trim=None, first=None, guide=None
) -> Strands:
    """Strands grown from a field in ``view``, in the world frame; ``trim`` = (mask, contour) cuts
    them to the mask in the view first, as the :class:`ContourConfig` says (:func:`trim_to_contour`);
    ``first``: points (view frame) the second pass seeds first, ``guide`` the map growth follows
    in the steered cells (:func:`grow_strands`)."""
    viewed = _bust_in(bust, view)
    strands = grow_strands(fld, viewed, growth or GrowthConfig(), first, guide)
    if trim is not None:
        mask, c = trim
        z = bust.front_z(view, mask.shape[0], FULL)
        keep = _near_roots(strands, viewed, c.scalp_keep * FULL.cell) if c.scalp_keep > 0 else None
        strands = trim_to_contour(strands, mask, z, FULL, c.margin, c.trim_back, keep, c.trim_outer, c.pull)
    if not view.is_identity:
        strands = strands.with_points(view.unapply(strands.points, FULL))
    return strands


def _near_roots(strands: Strands, bust, reach: float) -> np.ndarray:
    """(N,) bool: the vertices within ``reach`` (world) of their strand's root along it, and as
    close to the bust (the trim keeps them: :attr:`ContourConfig.scalp_keep`)."""
    near = strands.arclength <= reach
    idx = np.flatnonzero(near)
    near[idx] = bust.sdf(strands.points[idx].astype(np.float64)) <= reach
    return near


@dataclass
class Update(SingleView):
    """A multi-view step's results: :class:`SingleView`'s, plus R(Y), the current hair
    voxelized in the new view (3, D, H, W), and the user's own mask (the network saw
    ``mask``: that mask, the current silhouette where none was drawn, or with
    ``outline="add"`` the two joined)."""

    rotated: np.ndarray | None = None
    drawn_mask: np.ndarray | None = None
    """(S, S) bool: the sketch's own mask (the current silhouette when it has none)."""
    kept_mask: np.ndarray | None = None
    """(S, S) bool: the current hair's silhouette in the view (:func:`current_maps` of R(Y))."""


def current_maps(rotated: np.ndarray, size: int = IMAGE_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """The current hair as a map in its view: R(Y) (3, D, H, W) -> (orientation (2, S, S),
    mask (S, S)), from each pixel column's front-most occupied cell (nearest upsampling)."""
    from hairsketch.core.metrics import front_layer

    h, w = rotated.shape[2:]
    if size % w or size % h:
        raise ValueError(f"current_maps: image side {size} is not a multiple of the field's {h} x {w}")
    cols, xy = front_layer(rotated)
    norm = np.sqrt((xy**2).sum(0))
    mask = cols & (norm > 1e-6)
    xy = np.where(mask, xy / np.maximum(norm, 1e-6), 0.0)
    k = size // w
    up = lambda a: a.repeat(k, -2).repeat(k, -1)  # noqa: E731
    return up(xy).astype(np.float32), up(mask)


#: What an Update's mask means (module doc): ``"full"``, the hair's outline in the view (the
#: current silhouette where the sketch has no mask), or ``"add"``, joined with the current silhouette.
OUTLINES = ("full", "add")


def hair_outline(
    strands: Strands, view: View, bust: Bust | None = None, size: int = IMAGE_SIZE
) -> np.ndarray:
    """The hair's outline in ``view``: (S, S) bool, the pixels where the strands show in front
    of the bust (the hair a sketch's mask covers; the face stays out), closed over gaps of a
    pixel; where the app starts a new view's mask, for the user to edit."""
    from scipy import ndimage

    from hairsketch.core.raster import hair_maps

    if strands is None or len(strands) == 0:
        return np.zeros((size, size), bool)
    bust = bust or Bust.default()
    shown = np.asarray(hair_maps(strands.rotated(view), size, FULL, bust.front_z(view, size)).mask, bool)
    return shown | ndimage.binary_closing(np.pad(shown, 2), np.ones((3, 3), bool))[2:-2, 2:-2]


#: The new view's contour in an Update: carve, steer, trim and fill as a first build's, the fill only in
#: the columns the outline adds to the current hair's silhouette there (none with ``outline="add"``).
#: V2VNet's field already holds the current hair; filling the outline's columns on top of it added a
#: layer that the other views show (12 pairs of the v2 test split, a build then the same style's
#: sketch from the side or back: the front IoU against the truth 0.690 -> 0.670 with the fill, 0.705
#: without). Filling what the outline adds only (54 updates of the validation split, stop 22): the
#: update's own IoU 0.872 -> 0.877, the strokes inside its outline 11.7 deg -> 11.1, front / side /
#: back IoU 0.770 / 0.776 / 0.833 -> 0.767 / 0.778 / 0.836 (docs/MODELS.md).
UPDATE_CONTOUR = ContourConfig()


def update_view(
    strands: Strands,
    sketch: Sketch,
    bust: Bust | None = None,
    s2o: str = "s2o",
    v2v: str = "v2v",
    growth: GrowthConfig | None = None,
    progress=None,
    contour: ContourConfig | None = UPDATE_CONTOUR,
    outline: str = "full",
) -> Update:
    """The multi-view step: the current hair (world frame) and a sketch in a new view ->
    the updated field in that view -> strands (module doc); ``contour`` and ``outline`` as in
    :func:`update_from_maps`."""
    sketch_map, mask = sketch.rasterize(IMAGE_SIZE)
    return update_from_maps(
        strands,
        sketch_map,
        mask,
        sketch.view,
        bust,
        s2o,
        v2v,
        growth,
        progress,
        contour=contour,
        outline=outline,
    )


def update_from_maps(
    strands: Strands,
    sketch_map: np.ndarray,
    mask: np.ndarray,
    view: View,
    bust: Bust | None = None,
    s2o: str = "s2o",
    v2v: str = "v2v",
    growth: GrowthConfig | None = None,
    progress=None,
    given: np.ndarray | None = None,
    contour: ContourConfig | None = UPDATE_CONTOUR,
    outline: str = "full",
) -> Update:
    """:func:`update_view` from a rasterized sketch: map (2, S, S) and mask (S, S).

    ``given`` (2, S, S): a dense root-to-tip map for the drawn region (a portrait's, the
    image path) that V2VNet takes there instead of S2ONet's (which is then not run).
    ``outline``: what the mask means, one of :data:`OUTLINES` (module doc).
    ``contour``: the new view's outline (what V2VNet saw as the mask) and map constrain
    V2VNet's field and the strands as a first build's do (:mod:`~hairsketch.models.contour`), the
    fill only where the outline adds to the current silhouette, :data:`UPDATE_CONTOUR` by default;
    None: V2VNet's field alone.

    Raises :class:`BuildError` when there is no hair yet, or neither hair
    nor a mask to edit in this view.
    """
    from hairsketch.core.raster import voxelize

    if strands is None or len(strands) == 0:
        raise BuildError("there is no hair to update yet: build from a first sketch")
    if outline not in OUTLINES:
        raise BuildError(f"an Update's outline is one of {', '.join(OUTLINES)}, not {outline!r}")
    drawn = np.asarray(mask, bool)
    bust = bust or Bust.default()
    stage = _Stages(progress)
    with stage("load"):
        s2o_net, v2v_net = _networks(s2o, v2v, drawn)
    cfg, size = v2v_net.config, drawn.shape[0]
    with stage("rotate", "R(Y)"):
        box = box_for_grid((cfg.depth, cfg.volume_size, cfg.volume_size))
        rotated = voxelize(strands.rotated(view), box)
        kept_ori, kept_mask = current_maps(rotated, size)
        join = outline == "add"
        if join:
            net_mask = drawn | kept_mask
        else:  # the drawn mask in full; none drawn: the current outline, restyled by the strokes
            net_mask = drawn if drawn.any() else kept_mask
            drawn = net_mask
    if not net_mask.any():
        raise BuildError("the hair is not visible in this view and the sketch has no mask: draw the contour")
    with stage("s2o", "S2ONet"):
        orientation = (np.where(drawn, 0.0, kept_ori) if join else np.zeros_like(kept_ori)).astype(np.float32)
        if drawn.any():
            if given is not None:
                drawn_ori = np.asarray(given, np.float32)
                if drawn_ori.shape != (2, size, size):
                    raise BuildError(f"the given map is {drawn_ori.shape}; the networks take {size} px")
            else:
                drawn_ori = sketch_to_orientation(s2o_net, sketch_map, drawn)
            orientation = np.where(drawn, drawn_ori, orientation).astype(np.float32)
    with stage("v2v", "V2VNet"):
        depth = bust.depth_map(view, size, FULL)
        raw = raw_update_field(v2v_net, rotated, orientation, depth)
        added = np.zeros_like(net_mask) if join else net_mask & ~kept_mask  # the fill reaches these
        fld, guide = _growth_field(v2v_net, raw, net_mask, orientation, bust, view, contour, added)
    with stage("growth", "growth"):
        out = carry_looks(_grow(fld, bust, view, growth, _trim(net_mask, contour), guide=guide), strands)
    t = stage.times
    return Update(view, sketch_map, net_mask, orientation, depth, fld, out, t, rotated, drawn, kept_mask)
