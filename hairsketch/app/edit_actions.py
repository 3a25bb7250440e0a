"""The window's side of the hair-editing tools: choosing a tool, its settings, recording what it returns.

:class:`EditActions` is mixed into :class:`~hairsketch.app.main_window.App`
(as :class:`~hairsketch.app.documents.DocumentActions` is); it uses the
app's ``session``, ``sketch_panel``, ``strand_panel``, ``status``, ``error``
and ``_do``. The tools themselves are the pure state machines of
:mod:`hairsketch.app.edit_tools`; each operation they return is done with
``session.do`` (so it is undoable and journaled), and a user mistake
(:class:`~hairsketch.tools.errors.ToolError`, or the operation's own
refusal) is shown and changes nothing. A deform's drag shows its preview in
the strand view (only the selected strands' vertices are uploaded).
"""

from __future__ import annotations

import dearpygui.dearpygui as dpg
import numpy as np

from hairsketch.app import layout
from hairsketch.app.edit_tools import EDIT_TOOLS, EditOp
from hairsketch.core.sketch import Sketch
from hairsketch.tools.errors import ToolError

__all__ = ["EditActions", "TEXTURE_SIDE"]

TEXTURE_SIDE = 256
"""Texture images are reduced to at most this many pixels a side before they go into the session."""


class EditActions:
    """Edit-tool actions of the app (see the module doc)."""

    def set_edit_tool(self, name: str) -> None:
        """Make ``name`` (one of EDIT_TOOLS) the sketch panel's tool; the status bar says what it does."""
        if name not in EDIT_TOOLS:
            raise ValueError(f"unknown edit tool {name!r}; known: {', '.join(EDIT_TOOLS)}")
        self.strand_panel.end_preview()
        self.sketch_panel.set_editing(True)
        self.sketch_panel.edit.set_tool(name)
        layout.show_edit_tool(self, name)
        dpg.set_value(self._hint, layout.EDIT_HINTS[name])
        self.status(layout.EDIT_HINTS[name])
        self.sketch_panel.redraw()

    @property
    def edit_tool(self) -> str | None:
        """The active edit tool, or None while a sketch tool is active."""
        return self.sketch_panel.edit.tool if self.sketch_panel.editing else None

    # -- settings ---------------------------------------------------------------------------
    def set_brush(self, radius: float) -> None:
        """The scalp brush radius, sketch pixels (clamped to BRUSH_RANGE)."""
        self.sketch_panel.edit.set_brush(radius)
        dpg.set_value(self._edit_widgets["brush"], self.sketch_panel.edit.brush)
        self.sketch_panel.redraw()

    def set_radius(self, radius: float) -> None:
        """The deform handle radius, sketch pixels (clamped to RADIUS_RANGE)."""
        self.sketch_panel.edit.set_radius(radius)
        dpg.set_value(self._edit_widgets["radius"], self.sketch_panel.edit.radius)
        self.sketch_panel.redraw()

    def grow_size(self, factor: float) -> None:
        """Scale the brush or handle radius of the active tool (the [ and ] keys)."""
        e = self.sketch_panel.edit
        if self.edit_tool == "select":
            self.set_brush(e.brush * factor)
        elif self.edit_tool == "deform":
            self.set_radius(e.radius * factor)

    def set_edit_option(self, name: str, value) -> None:
        """``front_only`` (cut), ``mode`` (selection), ``factor`` (lengthen), ``root_rgb`` / ``tip_rgb``
        (colour, linear rgb in [0, 1]; ``tip_rgb`` None: one colour), ``curl_radius`` /
        ``curl_period`` (curl, mm) and ``roundness`` (curl, 0 to 1)."""
        curl = ("curl_radius", "curl_period", "roundness")
        if name not in ("front_only", "mode", "factor", "root_rgb", "tip_rgb", *curl):
            raise ValueError(f"unknown edit option {name!r}")
        setattr(self.sketch_panel.edit, name, value)
        if name in ("factor", *curl) and name in self._edit_widgets:  # the field shows what is set
            dpg.set_value(self._edit_widgets[name], float(value))

    # -- events and operations --------------------------------------------------------------
    def _take(self, result) -> None:
        """Record what a sketch-panel gesture returned: a new sketch or an edit operation, or a
        list of them in order (every pointer sample of a frame)."""
        if isinstance(result, list):
            for r in result:
                self._take(r)
            if not result:
                self._show_preview()
        elif isinstance(result, Sketch):
            self._do("sketch", {"sketch": result.to_dict()})
        elif isinstance(result, EditOp):
            self.record_edit(result)
        else:
            self._show_preview()

    def _panel_event(self, call) -> None:
        """Run one sketch-panel input ``call`` and record its result; tool errors are shown."""
        try:
            result = call()
        except ToolError as e:
            self.strand_panel.end_preview()
            self.error(str(e))
            return
        self._take(result)

    def _show_preview(self) -> None:
        e = self.sketch_panel.edit
        if e.preview_strands is not None and self.strand_panel.strands is e.strands:
            self.strand_panel.preview(e.preview_strands, e.selection)

    def record_edit(self, op: EditOp) -> bool:
        """Do ``op`` as a session operation; on success the status bar says what changed."""
        st = self.session.state
        before = (len(st.strands) if st.strands is not None else 0, st.strands.n_points if st.strands else 0)
        try:
            ok = self._do(op.kind, op.params)
        except Exception as e:  # a failure that is no user mistake: shown, the loop goes on
            ok = False
            self.error(f"internal error in {op.kind} ({type(e).__name__}: {e})")
        if not ok:
            self.strand_panel.end_preview()
            self.sketch_panel.redraw()
            return False
        self.status(_summary(op, before, self.session.state))
        return True

    def apply_edit(self, texture: np.ndarray | None = None) -> bool:
        """The Apply button of lengthen, colour and curl (``texture``: (H, W, 3) in [0, 1] for a texture)."""
        try:
            op = self.sketch_panel.edit.apply(texture)
        except ToolError as e:
            self.error(str(e))
            return False
        return self.record_edit(op)

    def apply_texture_path(self, path) -> bool:
        """Colour the selection (or all hair) from the image at ``path`` by each strand's root UV."""
        from hairsketch.core.images import load_rgb

        try:
            img = load_rgb(path)
        except (OSError, ValueError) as e:
            self.error(f"Cannot read the texture {path}: {e}")
            return False
        step = max(1, -(-max(img.shape[:2]) // TEXTURE_SIDE))
        return self.apply_edit(img[::step, ::step].astype(np.float32) / 255.0)

    def select_all(self, mode: str) -> bool:
        """``invert`` or ``clear`` the selection (buttons of the select tools)."""
        try:
            op = self.sketch_panel.edit.selection_op(mode)
        except ToolError as e:
            self.error(str(e))
            return False
        return self.record_edit(op)


def _summary(op: EditOp, before: tuple, state) -> str:
    """One status line for a finished edit operation (``before``: strands, vertices before it)."""
    s = state.strands
    n, pts = (len(s), s.n_points) if s is not None else (0, 0)
    sel = state.selection
    k = 0 if sel is None else int(np.count_nonzero(sel))
    if op.kind in ("cut", "trim"):
        removed = before[0] - n
        return f"{op.kind}: {before[1] - pts:,} vertices cut off, {removed:,} strands removed; {n:,} left"
    if op.kind == "select":
        return f"{k:,} of {n:,} strands selected" if k else "nothing selected"
    which = f"{k:,} selected strands" if k else f"all {n:,} strands"
    if op.kind == "deform":
        d = np.subtract(op.params["target"], op.params["handle"])
        return f"deform: moved {which} by ({d[0]:+.0f}, {d[1]:+.0f}) px"
    if op.kind == "lengthen":
        return f"lengthen: {which} scaled by {op.params['factor']:g} ({pts - before[1]:+,} vertices)"
    if op.kind == "curl":
        p = op.params
        shape = "curled" if p["roundness"] >= 0.5 else "waved"
        return f"curl: {which} {shape}, radius {p['radius'] * 1000:g} mm, a turn {p['period'] * 1000:g} mm"
    return f"colour: {which} recoloured" + (" from the texture" if "texture" in op.params else "")
