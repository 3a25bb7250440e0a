"""The editing tools as session operations: cut, trim, select, deform, lengthen, color, curl.

Each is a ``compute``/``apply`` pair like the other kinds (``operations.py``).
``params`` hold what the user did, in the sketch.json pixel frame of a view:
``"image_size": [W, H]`` (default 512 x 512) and ``"view"`` (default: the
state's view) frame every stroke, lasso and drag. ``outputs`` hold the result
compactly, enough for ``apply`` to rebuild the hair exactly without the tool:

* cut, trim: ``keep`` (S,) vertices kept per strand, ``cut_index`` (C,) the
  strands that end at a new point and ``cut_t`` (C,) its parameter on the
  crossed segment (``tools.cut.apply_cut``), ``n_cut``, ``n_removed``;
* select: ``selection`` (S,) bool;
* deform, lengthen, color, curl: the strands they changed (the selection, or
  all for lengthen, color and curl without one), in order, as a strands record
  (``points``, ``offsets``, ``colors``, ``widths``); replay compares it like a
  build's strands, so a strand one vertex longer after a float-level change
  upstream (the number of vertices a lengthen adds is discrete) is no regression.

Every bad input raises :class:`~hairsketch.tools.errors.ToolError` from
``compute`` (a one-line message); nothing is recorded then. The selection is
part of the state: a cut or trim re-indexes it to the strands that remain,
a build or a V2VNet edit clears it. The ``edit`` after a tool starts from the
edited strands (``State.strands``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hairsketch.core.frame import View
from hairsketch.core.strands import Strands, splice
from hairsketch.session.operations import OperationError, State, strands_from, strands_outputs
from hairsketch.tools.errors import ToolError

__all__ = ["TOOL_KINDS", "DEFAULT_IMAGE_SIZE", "curl_with", "cut_with"]

#: The image a tool's 2D input refers to when params give no ``image_size`` (the app's sketch size).
DEFAULT_IMAGE_SIZE = (512, 512)


def _hair(state: State, tool: str) -> Strands:
    from hairsketch.tools.checks import check_hair

    return check_hair(state.strands, tool)


def _frame(state: State, params: dict, tool: str) -> tuple[View, tuple[int, int]]:
    from hairsketch.tools.project import check_image_size

    if not isinstance(params, dict):
        raise ToolError(f"{tool}: params must be a mapping")
    view = state.view
    if params.get("view") is not None:
        try:
            view = View.from_dict(params["view"])
        except (ValueError, TypeError) as e:
            raise ToolError(f"{tool}: view: {e}") from None
    size = params.get("image_size", DEFAULT_IMAGE_SIZE)
    return view, check_image_size(tuple(size) if isinstance(size, list) else size, tool)


def _need(params: dict, key: str, tool: str):
    if key not in params or params[key] is None:
        raise ToolError(f"{tool}: params need {key!r}")
    return params[key]


def _recorded(outputs: dict, key: str, kind: str):
    try:
        return outputs[key]
    except (KeyError, TypeError):
        raise OperationError(f"{kind}: the recorded outputs lack {key!r}") from None


# -- cut and trim -------------------------------------------------------------------
def _cut_outputs(res) -> dict:
    return {
        "keep": np.asarray(res.keep, dtype=np.int64),
        "cut_index": np.asarray(res.cut_index, dtype=np.int64),
        "cut_t": np.asarray(res.cut_t, dtype=np.float64),
        "n_cut": int(res.n_cut),
        "n_removed": int(res.n_removed),
    }


def cut_with(strands: Strands, kind: str, params: dict, view: View, size: tuple[int, int]):
    """The ``cut`` (its stroke, ``front_only``) or ``trim`` (its lasso, ``mode``) operation's
    ``params`` done on ``strands`` in ``view``'s image of ``size``: the tool's result (``keep``,
    ``cut_index``, ``cut_t``, ...); an ``edit`` calls it to cut again (``session/carry.py``)."""
    if kind == "cut":
        from hairsketch.tools.cut import cut_strands

        front = params.get("front_only", False)
        if not isinstance(front, bool):
            raise ToolError(f"cut: front_only must be true or false, got {front!r}")
        return cut_strands(strands, _need(params, "stroke", "cut"), view, size, front_only=front)
    from hairsketch.tools.trim import trim_by_lasso

    return trim_by_lasso(
        strands, _need(params, "lasso", "trim"), view, size, mode=params.get("mode", "subtract")
    )


def _cut_compute(state: State, params: dict, progress=None) -> dict:
    return _cut_outputs(cut_with(_hair(state, "cut"), "cut", params, *_frame(state, params, "cut")))


def _trim_compute(state: State, params: dict, progress=None) -> dict:
    return _cut_outputs(cut_with(_hair(state, "trim"), "trim", params, *_frame(state, params, "trim")))


def _make_cut_apply(kind: str):
    def apply(state: State, params: dict, outputs: dict) -> State:
        from hairsketch.tools.cut import apply_cut

        if state.strands is None:
            raise OperationError(f"{kind}: there is no hair to {kind}")
        keep = np.asarray(_recorded(outputs, "keep", kind))
        idx = np.asarray(_recorded(outputs, "cut_index", kind))
        try:
            strands = apply_cut(state.strands, keep, idx, _recorded(outputs, "cut_t", kind))
        except ValueError as e:
            raise OperationError(f"{kind}: the recorded cut does not fit the hair ({e})") from None
        total = keep.astype(np.int64).copy()
        total[idx.astype(np.int64)] += 1
        try:  # an Update cuts the regrown hair again: in this frame (session/carry.py)
            view, size = _frame(state, params, kind)
        except ToolError as e:
            raise OperationError(str(e)) from None
        again = (kind, {**params, "view": view.to_dict(), "image_size": list(size)}, None)
        return replace(
            state,
            strands=strands,
            selection=_reindexed(state.selection, total >= 2),
            carried=(*state.carried, again),
        )

    return apply


def _reindexed(selection, stays: np.ndarray):
    if selection is None:
        return None
    sel = np.asarray(selection)[stays]
    return sel if sel.any() else None


# -- select -------------------------------------------------------------------------
def _select_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.tools.select import (
        MODES,
        combine_selection,
        paint_mask,
        select_by_stroke,
        select_on_scalp,
    )
    from hairsketch.tools.trim import lasso_mask

    strands = _hair(state, "select")
    if not isinstance(params, dict):
        raise ToolError("select: params must be a mapping")
    mode = params.get("mode", "replace")
    if mode not in MODES:
        raise ToolError(f"select: mode must be one of {', '.join(MODES)}; got {mode!r}")
    old = state.selection if state.selection is not None else np.zeros(len(strands), dtype=bool)
    if mode in ("invert", "clear"):
        return {"selection": combine_selection(old, None, mode)}
    view, size = _frame(state, params, "select")
    how = params.get("how")
    if how == "scalp":
        region = np.zeros(size[::-1], dtype=bool)
        if params.get("lasso") is not None:
            region |= lasso_mask(params["lasso"], size, "select")
        if params.get("paint") is not None:
            region |= paint_mask(params["paint"], params.get("radius", 12.0), size)
        if params.get("lasso") is None and params.get("paint") is None:
            raise ToolError("select: a scalp selection needs a 'lasso' or 'paint' region")
        if not region.any():
            raise ToolError("select: the painted region covers no pixel")
        new = select_on_scalp(strands, region, view)
        if not new.any():
            raise ToolError("select: no root facing the camera lies in the painted region")
    elif how == "stroke":
        new = select_by_stroke(
            strands, _need(params, "stroke", "select"), view, size,
            threshold=params.get("threshold"), grow=params.get("grow"),
        )  # fmt: skip
    else:
        raise ToolError(f"select: 'how' must be 'scalp' or 'stroke', got {how!r}")
    return {"selection": combine_selection(old, new, mode)}


def _select_apply(state: State, params: dict, outputs: dict) -> State:
    sel = np.asarray(_recorded(outputs, "selection", "select"))
    n = 0 if state.strands is None else len(state.strands)
    if sel.dtype != bool or sel.shape != (n,):
        raise OperationError(f"select: the recorded {sel.dtype} {sel.shape} does not fit {n} strands")
    return replace(state, selection=sel if sel.any() else None)


# -- deform, lengthen, color: the selected strands change ------------------------
def _wisp_outputs(out: Strands, idx: np.ndarray) -> dict:
    """The changed strands ``idx`` of the tool's result, as a strands record (compared by replay
    like a build's strands: count, matched vertex distance, colour)."""
    return strands_outputs(out.subset(idx))


def _apply_wisp(state: State, kind: str, outputs: dict, allow_none: bool) -> State:
    strands, sel = _changed_base(state, kind, allow_none=allow_none)
    idx = np.flatnonzero(sel)
    wisp = strands_from(outputs)
    if len(wisp) != len(idx):
        raise OperationError(f"{kind}: the recorded {len(wisp)} strands do not fit the {len(idx)} selected")
    return replace(state, strands=splice(strands, idx, wisp))


def _selection(state: State, strands: Strands, tool: str, allow_none: bool) -> np.ndarray:
    from hairsketch.tools.checks import check_selection

    return check_selection(state.selection, len(strands), tool, allow_none=allow_none)


def _deform_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.tools.deform import deform_wisp

    strands = _hair(state, "deform")
    sel = _selection(state, strands, "deform", allow_none=False)
    view, size = _frame(state, params, "deform")
    out = deform_wisp(
        strands, sel, view, size, _need(params, "handle", "deform"), _need(params, "target", "deform"),
        _need(params, "radius", "deform"),
    )  # fmt: skip
    return _wisp_outputs(out, np.flatnonzero(sel))


def _deform_apply(state: State, params: dict, outputs: dict) -> State:
    return _apply_wisp(state, "deform", outputs, allow_none=False)


def _changed_base(state: State, kind: str, allow_none: bool = False) -> tuple[Strands, np.ndarray]:
    if state.strands is None:
        raise OperationError(f"{kind}: there is no hair")
    sel = state.selection
    if sel is None:
        if not allow_none:
            raise OperationError(f"{kind}: nothing is selected")
        sel = np.ones(len(state.strands), dtype=bool)
    return state.strands, np.asarray(sel)


def _lengthen_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.tools.lengthen import lengthen_strands

    strands = _hair(state, "lengthen")
    sel = _selection(state, strands, "lengthen", allow_none=True)
    out = lengthen_strands(strands, _need(params, "factor", "lengthen"), state.selection)
    return _wisp_outputs(out, np.flatnonzero(sel))


def _lengthen_apply(state: State, params: dict, outputs: dict) -> State:
    return _apply_wisp(state, "lengthen", outputs, allow_none=True)


def _color_compute(state: State, params: dict, progress=None) -> dict:
    from hairsketch.tools.color import color_strands, texture_strands

    strands = _hair(state, "color")
    sel = _selection(state, strands, "color", allow_none=True)
    if not isinstance(params, dict):
        raise ToolError("color: params must be a mapping")
    if params.get("texture") is not None:
        out = texture_strands(strands, params["texture"], state.selection)
    elif params.get("root") is not None:
        out = color_strands(strands, params["root"], params.get("tip"), state.selection)
    else:
        raise ToolError("color: params need a 'root' colour (and an optional 'tip') or a 'texture' image")
    return _wisp_outputs(out, np.flatnonzero(sel))


def _color_apply(state: State, params: dict, outputs: dict) -> State:
    return _apply_wisp(state, "color", outputs, allow_none=True)


def curl_with(strands: Strands, params: dict, selection) -> Strands:
    """``strands`` curled as the ``curl`` operation's ``params`` say (radius, period, roundness,
    seed), the ``selection`` (S,) bool or None (all); an ``edit`` calls it to curl again."""
    from hairsketch.tools.curl import curl_strands

    if not isinstance(params, dict):
        raise ToolError("curl: params must be a mapping")
    roundness, seed = params.get("roundness", 1.0), params.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ToolError(f"curl: seed must be an integer, got {seed!r}")
    radius, period = _need(params, "radius", "curl"), _need(params, "period", "curl")
    return curl_strands(strands, radius, period, selection, roundness=roundness, seed=seed)


def _curl_compute(state: State, params: dict, progress=None) -> dict:
    strands = _hair(state, "curl")
    sel = _selection(state, strands, "curl", allow_none=True)
    return _wisp_outputs(curl_with(strands, params, state.selection), np.flatnonzero(sel))


def _curl_apply(state: State, params: dict, outputs: dict) -> State:
    out = _apply_wisp(state, "curl", outputs, allow_none=True)
    sel = _changed_base(state, "curl", allow_none=True)[1]
    roots = np.array(state.strands.roots[sel], np.float32)  # before the curl: the roots stay
    return replace(out, carried=(*state.carried, ("curl", dict(params), roots)))


def _kinds():
    from hairsketch.session.operations import OpKind

    return [
        OpKind("cut", _make_cut_apply("cut"), _cut_compute),
        OpKind("trim", _make_cut_apply("trim"), _trim_compute),
        OpKind("select", _select_apply, _select_compute),
        OpKind("deform", _deform_apply, _deform_compute),
        OpKind("lengthen", _lengthen_apply, _lengthen_compute),
        OpKind("color", _color_apply, _color_compute),
        OpKind("curl", _curl_apply, _curl_compute),
    ]


TOOL_KINDS = _kinds()
