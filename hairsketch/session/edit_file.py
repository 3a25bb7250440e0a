"""One editing tool applied to a session file or a strands file (``hairsketch edit``).

The tool's input is a small JSON mapping in the sketch.json pixel frame: the
operation's params (``tool_ops.py``), e.g. ``{"image_size": [512, 512],
"stroke": [[x, y], ...]}`` for a cut, ``{"handle": [x, y], "target": [x, y],
"radius": 40}`` for a deform or ``{"radius": 0.006, "period": 0.025}`` for a
curl (metres); ``view`` defaults to the session's current view
(the front view for a strands file). A ``.hairsession`` source gets the
operation recorded (undoable, replayable) and is written to the output
session; a strands file gets the tool applied and the strands written.
An optional ``select`` input picks the wisp first (a ``select`` operation).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from hairsketch.session.operations import KINDS, State
from hairsketch.tools.errors import ToolError

__all__ = ["TOOLS", "PARAM_KEYS", "load_input", "edit_file"]

TOOLS = ("cut", "trim", "select", "deform", "lengthen", "color", "curl")
#: Keys an input file may hold.
PARAM_KEYS = frozenset(
    {"image_size", "view", "stroke", "lasso", "paint", "radius", "how", "mode", "threshold", "grow",
     "front_only", "handle", "target", "factor", "root", "tip", "period", "roundness", "seed"}
)  # fmt: skip


def load_input(path: str | os.PathLike | None) -> dict:
    """The params in a tool's JSON input file ({} for None); :class:`ToolError` names the problem."""
    if path is None:
        return {}
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ToolError(f"edit: cannot read the input {path} ({getattr(e, 'strerror', None) or e})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ToolError(f"edit: {path} is not JSON ({e.msg} at line {e.lineno})") from None
    if not isinstance(data, dict):
        raise ToolError(f"edit: {path} must hold a JSON object of tool params")
    unknown = sorted(set(data) - PARAM_KEYS)
    if unknown:
        raise ToolError(f"edit: {path}: unknown keys {unknown}; known: {sorted(PARAM_KEYS)}")
    return data


def _apply(state: State, kind: str, params: dict) -> State:
    op = KINDS[kind]
    return op.apply(state, params, op.compute(state, params))


def edit_file(source, tool: str, params: dict, out, select: dict | None = None) -> str:
    """Apply ``tool`` with ``params`` to ``source`` and write ``out``; returns a one-line summary."""
    from hairsketch.session.session import Session
    from hairsketch.strands.io import load_strands, save_strands

    if tool not in TOOLS:
        raise ToolError(f"edit: unknown tool {tool!r}; tools: {', '.join(TOOLS)}")
    source, out = str(source), str(out)
    if source.endswith(".hairsession"):
        if not out.endswith(".hairsession"):
            raise ToolError(f"edit: a session edit writes a .hairsession, not {out}")
        s = Session.load(source)
        if select is not None:
            s.do("select", select)
        state = s.do(tool, params)
        s.save(out)
        what = f"{len(s)} operations, the last a {tool}"
    else:
        if tool == "select":
            raise ToolError("edit: a strands file holds no selection; use a .hairsession, or --select")
        state = State(strands=load_strands(source))
        if select is not None:
            state = _apply(state, "select", select)
        state = _apply(state, tool, params)
        save_strands(out, state.strands)
        what = tool
    hair = state.strands
    sel = "" if state.selection is None else f", {int(state.selection.sum())} selected"
    return f"wrote {out}: {what}; {len(hair)} strands, {hair.n_points} points{sel}"
