"""Session operations as plain data, and how each one changes the state.

An operation is ``{"kind": str, "params": plain, "outputs": plain}``
(plain: numbers, strings, lists, dicts and numpy arrays; see
``fileformat.py``). ``params`` is what the user did, ``outputs`` what came
out. Each kind has two pure functions:

* ``compute(state, params) -> outputs``: do the work (the networks, growth);
  used when the user acts and when a session is replayed;
* ``apply(state, params, outputs) -> state``: the new state from recorded
  outputs, with no recomputation (undo, redo and loading use only this).

Kinds: ``view`` (turn the bust), ``sketch`` (the sketch of the current
view), ``clear`` (drop the current view's sketch), ``build`` (the
single-view pipeline on the current sketch), ``edit`` (the multi-view
step: V2VNet updates the current hair from the current view's sketch, its
mask the hair's outline there in full (``outline: "full"``; a sketch with
no mask keeps the current outline) or joined with the current silhouette
(``"add"``, every ``edit`` recorded without the key); its outputs add
``rotated``, R(Y)), ``portrait`` (a photo placed in a
view: its mask becomes the view's sketch mask, and a ``build`` there with no
strokes takes the photo's orientation map, on the mask as edited, straight to
O2VNet; an ``edit`` in a view with a photo feeds V2VNet the photo's map, the
strokes' tangents on their own pixels, instead of S2ONet's). The editing
tools ``cut``, ``trim``, ``select``, ``deform``, ``lengthen`` and ``color``
are in ``tool_ops.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch
from hairsketch.core.strands import Strands

__all__ = ["KINDS", "OpKind", "OperationError", "State", "make_op", "strands_outputs", "strands_from"]


class OperationError(ValueError):
    """An operation that cannot be done in the current state, or malformed operation data."""


@dataclass(frozen=True, eq=False)
class State:
    """What the user sees: the view, the sketch per view, and the current hair.

    sketches : ((view dict items), Sketch) pairs, one per view sketched in
    orientation : (2, 128, 128) float32 S2ONet map of the last build, or None
    field : (3, D, H, W) float32 field of the last build, in ``field_view``
    strands : the current hair in the world frame, or None
    edited : the hair has been edited (``edit``) since its last ``build``
    selection : (S,) bool selected strands, or None
    """

    view: View = View()
    sketches: tuple[tuple[View, Sketch], ...] = ()
    orientation: np.ndarray | None = None
    field: np.ndarray | None = None
    field_view: View = View()
    strands: Strands | None = None
    edited: bool = False
    """Whether the current hair went through a V2VNet edit since its last build."""
    selection: np.ndarray | None = None
    """(S,) bool over the current strands: the selected wisp (``select``), or None for nothing."""
    portraits: tuple[tuple[View, dict], ...] = ()
    """(view, portrait) pairs: the photo placed in that view (see ``portrait`` below)."""
    carried: tuple = ()
    """The shape edits in effect since the last ``build``, in order: (kind ``cut``, ``trim`` or
    ``curl``, params with the view and image size resolved, the roots a curl curled or None). An
    ``edit`` does them again on the strands it regrows (:mod:`~hairsketch.session.carry`)."""

    @property
    def portrait(self) -> dict | None:
        """The portrait of the current view (``image`` bytes, ``alignment``, ``mask``,
        ``orientation``), or None."""
        return next((p for v, p in self.portraits if v == self.view), None)

    @property
    def sketch(self) -> Sketch | None:
        """The sketch of the current view, or None."""
        return next((s for v, s in self.sketches if v == self.view), None)

    def with_sketch(self, sketch: Sketch) -> State:
        """This state with ``sketch`` as the sketch of its view (replacing any)."""
        rest = tuple((v, s) for v, s in self.sketches if v != sketch.view)
        return replace(self, sketches=(*rest, (sketch.view, sketch)))


def strands_outputs(strands: Strands) -> dict:
    """A Strands as plain arrays for an operation's outputs."""
    return {
        "points": np.asarray(strands.points),
        "offsets": np.asarray(strands.offsets),
        "colors": np.asarray(strands.colors),
        "widths": np.asarray(strands.widths),
    }


def strands_from(outputs: dict) -> Strands:
    from hairsketch.session.checks import check_strand_outputs

    if not isinstance(outputs, dict):
        raise OperationError(f"the recorded outputs must be a mapping, got {type(outputs).__name__}")
    check_strand_outputs(outputs)
    try:
        return Strands(outputs["points"], outputs["offsets"], outputs["colors"], outputs["widths"])
    except (KeyError, ValueError, TypeError) as e:
        raise OperationError(f"the recorded strands are malformed ({e})") from None


def _view_params(params) -> View:
    try:
        return View.from_dict(params)
    except (ValueError, TypeError, AttributeError) as e:
        raise OperationError(f"view: {e}") from None


# -- view ------------------------------------------------------------------------
def _view_apply(state: State, params: dict, outputs: dict) -> State:
    return replace(state, view=_view_params(params))


# -- sketch ------------------------------------------------------------------------
def _sketch_of(params: dict) -> Sketch:
    if not isinstance(params, dict) or "sketch" not in params:
        raise OperationError("sketch: params need a 'sketch' mapping")
    return Sketch.from_dict(params["sketch"], "sketch operation")


def _sketch_apply(state: State, params: dict, outputs: dict) -> State:
    sketch = _sketch_of(params)
    return replace(state, view=sketch.view).with_sketch(sketch)


def _clear_apply(state: State, params: dict, outputs: dict) -> State:
    return replace(state, sketches=tuple((v, s) for v, s in state.sketches if v != state.view))


# -- build ---------------------------------------------------------------------------
def _check_growth_params(kind: str, params) -> None:
    from hairsketch.session.checks import check_params

    if not isinstance(params, dict):
        raise OperationError(f"{kind}: params must be a mapping, got {type(params).__name__}")
    check_params(kind, params, kind)


def _build_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.models.contour import ContourConfig
    from hairsketch.pipeline import build_single_view
    from hairsketch.strands.growth import GrowthConfig

    sketch = state.sketch
    if sketch is None:
        raise OperationError("build: there is no sketch in this view; draw the hair contour first")
    _check_growth_params("build", params)
    growth = GrowthConfig(n_roots=int(params.get("roots", 10000)), seed=int(params.get("seed", 0)))
    kw = dict(
        growth=growth, progress=progress, contour=ContourConfig() if params.get("contour", True) else None
    )
    if state.portrait is not None and not sketch.strokes:  # the image path: the photo's map, no S2ONet
        from hairsketch.pipeline import build_from_orientation
        from hairsketch.tools.portrait.build import orientation_on_mask, recolor

        p = state.portrait
        mask = sketch.rasterize()[1]  # the mask as the user edited it
        ori = orientation_on_mask(p, mask, sketch.view, progress)
        res = build_from_orientation(ori, mask, sketch.view, o2v=params.get("o2v", "o2v"), **kw)
        res.strands = recolor(res.strands, p.get("hair_color"))
    else:
        res = build_single_view(sketch, s2o=params.get("s2o", "s2o"), o2v=params.get("o2v", "o2v"), **kw)
    return {
        "orientation": res.orientation.astype(np.float32),
        "field": res.field.astype(np.float32),
        "field_view": res.view.to_dict(),
        **strands_outputs(res.strands),
        "timings": dict(res.timings),
    }


def _build_apply(state: State, params: dict, outputs: dict) -> State:
    if not isinstance(outputs, dict):
        raise OperationError(f"build: the recorded outputs must be a mapping, got {type(outputs).__name__}")
    try:
        return replace(
            state,
            orientation=np.asarray(outputs["orientation"]),
            field=np.asarray(outputs["field"]),
            field_view=_view_params(outputs["field_view"]),
            strands=strands_from(outputs),
            edited=False,
            selection=None,
            carried=(),
        )
    except KeyError as e:
        raise OperationError(f"build: the recorded outputs lack {e}") from None


def _edit_apply(state: State, params: dict, outputs: dict) -> State:
    out = _build_apply(state, params, outputs)
    if not state.carried:
        return replace(out, edited=True)
    from hairsketch.session.carry import carried_onto

    return replace(out, edited=True, carried=carried_onto(state.carried, state.strands, out.strands))


# -- edit (V2VNet) ------------------------------------------------------------------
def _edit_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.pipeline import update_view
    from hairsketch.strands.growth import GrowthConfig

    if state.strands is None:
        raise OperationError("edit: there is no hair yet; build from a first sketch")
    sketch = state.sketch
    if sketch is None:
        raise OperationError("edit: there is no sketch in this view; sketch the change first")
    _check_growth_params("edit", params)
    growth = GrowthConfig(n_roots=int(params.get("roots", 10000)), seed=int(params.get("seed", 0)))
    nets = dict(s2o=params.get("s2o", "s2o"), v2v=params.get("v2v", "v2v"), growth=growth, progress=progress)
    nets["outline"] = params.get("outline", "add")  # recorded before the key: "add" (make_op)
    if state.portrait is not None:  # a photo in this view: its map (with the strokes on theirs), no S2ONet
        from hairsketch.pipeline import update_from_maps
        from hairsketch.tools.portrait.build import map_with_strokes, orientation_on_mask

        sketch_map, mask = sketch.rasterize()
        photo = orientation_on_mask(state.portrait, mask, sketch.view, progress)
        ori = map_with_strokes(photo, sketch_map, mask)
        res = update_from_maps(state.strands, sketch_map, mask, sketch.view, given=ori, **nets)
    else:
        res = update_view(state.strands, sketch, **nets)
    if state.carried:  # the cuts, trims and curls since the build, done again (session/carry.py)
        from hairsketch.session.carry import redo_edits

        added = res.drawn_mask & ~res.kept_mask
        res.strands = redo_edits(state.carried, state.strands, res.strands, res.view, added)
    return {
        "orientation": res.orientation.astype(np.float32),
        "rotated": res.rotated.astype(np.float32),
        "field": res.field.astype(np.float32),
        "field_view": res.view.to_dict(),
        **strands_outputs(res.strands),
        "timings": dict(res.timings),
    }


# -- portrait (a photo aligned in a view: its mask becomes the view's sketch mask) -------------
def _portrait_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.tools.portrait.align import Alignment
    from hairsketch.tools.portrait.build import hair_color, portrait_maps

    if not isinstance(params, dict) or not isinstance(params.get("image"), bytes):
        raise OperationError("portrait: params need the photo's 'image' bytes")
    view = _view_params(params.get("view", {}))
    given = params.get("alignment")
    given = None if given is None else Alignment(np.asarray(given))
    maps = portrait_maps(params["image"], view, given, progress=progress)
    face = maps.face
    return {
        "alignment": np.asarray(maps.alignment.matrix, np.float64),
        "face_box": np.zeros(0) if face is None else np.asarray(face.box, np.float64),
        "landmarks": np.zeros((0, 2)) if face is None else np.asarray(face.landmarks, np.float64),
        "mask": np.asarray(maps.mask, bool),
        "orientation": np.asarray(maps.orientation, np.float32),
        "hair_color": np.asarray(hair_color(maps) if maps.mask.any() else np.zeros(0), np.float64),
        "note": maps.note,
        "timings": dict(maps.timings),
    }


def _portrait_apply(state: State, params: dict, outputs: dict) -> State:
    from hairsketch.core.sketch import mask_to_polygons

    view = _view_params(params.get("view", {}))
    try:
        mask, ori = np.asarray(outputs["mask"], bool), np.asarray(outputs["orientation"], np.float32)
        entry = {
            "image": params["image"],
            "alignment": np.asarray(outputs["alignment"]),
            "mask": mask,
            "orientation": ori,
        }
        color = np.asarray(outputs.get("hair_color", np.zeros(0)), np.float64)
        entry["hair_color"] = color if color.shape == (3,) else None
    except KeyError as e:
        raise OperationError(f"portrait: the recorded operation lacks {e}") from None
    old = next((s for v, s in state.sketches if v == view), None)
    sketch = Sketch(mask.shape[::-1], view, mask_to_polygons(mask), ())
    if old is not None:  # keep strokes drawn over an earlier photo
        sketch = sketch.with_strokes(old.scaled_to(mask.shape[0]).strokes)
    rest = tuple((v, p) for v, p in state.portraits if v != view)
    return replace(state, view=view, portraits=(*rest, (view, entry))).with_sketch(sketch)


def _nothing(state: State, params: dict, progress=None) -> dict:
    return {}


@dataclass(frozen=True)
class OpKind:
    """One kind of operation: its pure ``compute`` and ``apply`` (see the module doc)."""

    name: str
    apply: Callable[[State, dict, dict], State]
    compute: Callable[..., dict] = _nothing
    heavy: bool = False
    """Whether ``compute`` runs the networks or growth (the app runs it off the UI thread)."""


KINDS: dict[str, OpKind] = {
    k.name: k
    for k in (
        OpKind("view", _view_apply),
        OpKind("sketch", _sketch_apply),
        OpKind("clear", _clear_apply),
        OpKind("build", _build_apply, _build_compute, heavy=True),
        OpKind("edit", _edit_apply, _edit_compute, heavy=True),
        OpKind("portrait", _portrait_apply, _portrait_compute, heavy=True),
    )
}


def _register_tools() -> None:
    from hairsketch.session.tool_ops import TOOL_KINDS

    KINDS.update({k.name: k for k in TOOL_KINDS})


def make_op(kind: str, params: dict | None = None, outputs: dict | None = None) -> dict:
    """A new operation record; ``kind`` must be registered. An ``edit``'s ``outline`` is written
    out (``"full"`` unless given): a recorded ``edit`` without it means ``"add"``, what every
    ``edit`` did before the key existed, so sessions written before it replay as they were."""
    if kind not in KINDS:
        raise OperationError(f"unknown operation {kind!r}; known: {', '.join(KINDS)}")
    params = dict(params or {})
    if kind == "edit":
        params.setdefault("outline", "full")
    return {"kind": kind, "params": params, "outputs": outputs or {}}


_register_tools()
