"""The sketch panel's hair-editing tools as pure state machines: cut, trim, select, deform, lengthen, colour,
curl.

No GUI here, as in :mod:`hairsketch.app.sketch_tools`: an :class:`EditTools`
is fed ``press(x, y)``, ``drag(x, y)`` and ``release(x, y)`` in **panel
pixels** and answers with an :class:`EditOp` (a session operation's kind and
params) for the window to record with ``session.do``, or None when the
gesture did nothing. Lengthen, colour and curl are not gestures: :meth:`EditTools.apply`
returns their operation from the current settings. User mistakes (no hair
yet, nothing selected, a factor <= 0, a colour out of range) raise
:class:`~hairsketch.tools.errors.ToolError` with a one-line message and leave
the tools as they were before the gesture; the window shows the message.

Conventions
-----------
* Every 2D parameter is in the sketch.json pixel frame of the current view,
  ``image_size = (SKETCH_SIZE, SKETCH_SIZE)`` (``docs/SESSION_FORMAT.md``);
  panel pixels scale by ``SKETCH_SIZE / panel_size``.
* ``cut``: one stroke (``front_only`` keeps strands hidden behind others).
  ``trim``: a lasso subtracted from the hair's own silhouette (Mask - on the
  hair; with Shift held, ``mode`` add, which the trim refuses: a larger mask
  needs an Update). ``select``: a paint brush of ``brush`` sketch pixels over the scalp.
  ``select_stroke``: one stroke traced along a wisp. Both selections combine
  with the current one by ``mode`` (``replace``, ``add``, ``subtract``; a
  gesture's own ``mode`` overrides it, e.g. Shift / Ctrl held);
  :meth:`EditTools.selection_op` gives ``invert`` and ``clear``.
* ``deform``: press on the wisp, drag; the handle pulls the selected
  strands' vertices within ``radius`` sketch pixels of it. During the drag
  :attr:`EditTools.preview_strands` holds ``WispDeform.solve(target)`` (one
  factorization per press, reused by every drag); release records the drag.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hairsketch.app.sketch_tools import MIN_LASSO_AREA, SKETCH_SIZE, Gesture, _polygon_area
from hairsketch.core.frame import View
from hairsketch.tools.errors import ToolError

__all__ = [
    "BRUSH_RANGE",
    "EDIT_TOOLS",
    "EditOp",
    "EditTools",
    "GESTURE_TOOLS",
    "IMAGE_SIZE",
    "RADIUS_RANGE",
    "SELECT_MODES",
]

EDIT_TOOLS = ("cut", "trim", "select", "select_stroke", "deform", "lengthen", "color", "curl")
GESTURE_TOOLS = ("cut", "trim", "select", "select_stroke", "deform")
SELECT_MODES = ("replace", "add", "subtract")
BRUSH_RANGE = (2.0, 120.0)
"""Scalp brush radius, sketch pixels (min, max)."""
RADIUS_RANGE = (5.0, 250.0)
"""Deform handle radius, sketch pixels (min, max)."""
IMAGE_SIZE = (SKETCH_SIZE, SKETCH_SIZE)
NO_HAIR = "{tool}: there is no hair yet; draw a mask and strokes, then Build"
NO_SELECTION = "deform: nothing is selected; select a wisp first (Select on the scalp or Select by stroke)"


@dataclass(frozen=True)
class EditOp:
    """A session operation to record: ``session.do(op.kind, op.params)``."""

    kind: str
    params: dict


def _rgb(value, what: str) -> list[float]:
    a = np.asarray(value, np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or a.min() < 0.0 or a.max() > 1.0:
        raise ToolError(f"color: the {what} colour must be three values in [0, 1], got {value!r}")
    return [float(v) for v in a]


@dataclass
class EditTools(Gesture):
    """The active edit tool, its settings and the gesture in progress (see the module doc).

    strands : the current hair (None before a build); selection : (S,) bool or None
    """

    view: View = field(default_factory=View)
    strands: object = None
    selection: np.ndarray | None = None
    tool: str = "cut"
    panel_size: float = SKETCH_SIZE
    front_only: bool = False
    brush: float = 16.0
    radius: float = 60.0
    mode: str = "replace"
    factor: float = 1.25
    curl_radius: float = 6.0
    """The curl tool's radius, millimetres."""
    curl_period: float = 25.0
    """The curl tool's length of one turn, millimetres."""
    roundness: float = 1.0
    """The curl tool's shape: 1 a helix (ringlets), 0 a planar wave."""
    root_rgb: tuple = (0.3, 0.12, 0.05)
    tip_rgb: tuple | None = (0.75, 0.55, 0.3)
    preview_strands: object = None
    """The deformed hair of the drag in progress (``deform``), else None."""
    _points: list = field(default_factory=list)
    _gesture_mode: str | None = None
    _deform: object = None

    # -- set-up -------------------------------------------------------------------------
    def set_tool(self, tool: str) -> None:
        if tool not in EDIT_TOOLS:
            raise ValueError(f"unknown edit tool {tool!r}; known: {', '.join(EDIT_TOOLS)}")
        self.tool = tool
        self.cancel()

    def show(self, strands, selection, view: View) -> None:
        """Work on the session's ``strands`` and ``selection`` in ``view``; drops any gesture."""
        self.strands, self.view = strands, view
        self.selection = None if selection is None else np.asarray(selection, bool)
        self.cancel()

    def cancel(self) -> None:
        """Drop the gesture in progress (and any deform preview)."""
        self._points, self._gesture_mode, self._deform, self.preview_strands = [], None, None, None

    def set_brush(self, radius: float) -> None:
        self.brush = float(np.clip(radius, *BRUSH_RANGE))

    def set_radius(self, radius: float) -> None:
        self.radius = float(np.clip(radius, *RADIUS_RANGE))

    @property
    def n_selected(self) -> int:
        return 0 if self.selection is None else int(np.count_nonzero(self.selection))

    # -- events ---------------------------------------------------------------------------
    def press(self, x: float, y: float, mode: str | None = None) -> None:
        """Start a gesture; ``mode`` (add / subtract) overrides :attr:`mode` for a selection.

        Raises ToolError (and starts nothing) with no hair, or a deform with nothing selected.
        """
        self.cancel()
        if self.tool not in GESTURE_TOOLS:
            return
        if self.strands is None or len(self.strands) == 0:
            raise ToolError(NO_HAIR.format(tool=self.tool.replace("_", " ")))
        p = self._sample(x, y)
        if self.tool == "deform":
            if self.n_selected == 0:
                raise ToolError(NO_SELECTION)
            from hairsketch.tools.deform import WispDeform

            self._deform = WispDeform(self.strands, self.selection, self.view, IMAGE_SIZE, p, self.radius)
        if mode is not None and mode not in SELECT_MODES:
            raise ValueError(f"unknown selection mode {mode!r}; known: {', '.join(SELECT_MODES)}")
        self._gesture_mode = mode
        self._points = [p]

    def drag(self, x: float, y: float) -> None:
        if not self._points:
            return
        p = self._sample(x, y)
        if self.tool == "deform":
            if p != self._points[-1]:
                self._points = [self._points[0], p]
                self.preview_strands = self._deform.solve(np.array(p))
        else:
            self._keep(p)

    def release(self, x: float, y: float) -> EditOp | None:
        """End the gesture; returns the operation to record, or None when it did nothing."""
        if not self._points:
            return None
        self.drag(x, y)
        pts, tool = self.preview, self.tool
        mode = self._gesture_mode or self.mode
        self.cancel()
        size = list(IMAGE_SIZE)
        if tool == "cut":
            if len(pts) < 2:
                return None
            return EditOp("cut", {"stroke": pts, "image_size": size, "front_only": bool(self.front_only)})
        if tool == "trim":
            if len(pts) < 3 or _polygon_area(pts) < MIN_LASSO_AREA:
                return None
            params = {"lasso": pts, "image_size": size}
            if mode == "add":  # Shift: an enlarged mask, which the trim refuses (it needs an Update)
                params["mode"] = "add"
            return EditOp("trim", params)
        if tool == "select":
            return EditOp(
                "select",
                {"how": "scalp", "paint": [pts], "radius": self.brush, "image_size": size, "mode": mode},
            )
        if tool == "select_stroke":
            if len(pts) < 2:
                return None
            return EditOp("select", {"how": "stroke", "stroke": pts, "image_size": size, "mode": mode})
        # deform: a click without a drag moves nothing
        if len(pts) < 2 or np.hypot(*(pts[1] - pts[0])) < 0.5:
            return None
        return EditOp(
            "deform",
            {
                "handle": [float(v) for v in pts[0]],
                "target": [float(v) for v in pts[1]],
                "radius": float(self.radius),
                "image_size": size,
            },
        )

    # -- one-shot tools -------------------------------------------------------------------
    def apply(self, texture: np.ndarray | None = None, tool: str | None = None) -> EditOp:
        """The ``lengthen``, ``color`` or ``curl`` operation of the current settings (on the
        selection, or all).

        texture : (H, W, 3) float image in [0, 1]: a texture colouring (``color`` whatever the tool)
        tool : ``lengthen``, ``color`` or ``curl`` (default: the active tool)
        """
        tool = "color" if texture is not None else tool or self.tool
        if tool not in ("lengthen", "color", "curl"):
            raise ValueError(f"{tool} is a gesture tool: drag in the sketch panel")
        if self.strands is None or len(self.strands) == 0:
            raise ToolError(NO_HAIR.format(tool=tool))
        if tool == "curl":
            r, period, rnd = (float(v) for v in (self.curl_radius, self.curl_period, self.roundness))
            if not (np.isfinite(r) and np.isfinite(period) and r > 0 and period > 0):
                raise ToolError(f"curl: the radius and a turn's length must be > 0 mm, got {r:g}, {period:g}")
            return EditOp("curl", {"radius": r / 1000.0, "period": period / 1000.0, "roundness": rnd})
        if tool == "lengthen":
            f = float(self.factor)
            if not np.isfinite(f) or f <= 0:
                raise ToolError(f"lengthen: the factor must be above 0, got {self.factor!r}")
            return EditOp("lengthen", {"factor": f})
        if texture is not None:
            img = np.asarray(texture, np.float32)
            if img.ndim != 3 or img.shape[2] != 3 or not np.all(np.isfinite(img)):
                raise ToolError(f"color: the texture must be an (H, W, 3) image, got shape {img.shape}")
            if img.min() < 0.0 or img.max() > 1.0:
                raise ToolError("color: the texture's values must lie in [0, 1]")
            return EditOp("color", {"texture": img})
        tip = None if self.tip_rgb is None else _rgb(self.tip_rgb, "tip")
        return EditOp("color", {"root": _rgb(self.root_rgb, "root"), "tip": tip})

    def selection_op(self, mode: str) -> EditOp:
        """``invert`` or ``clear`` the selection as an operation."""
        if mode not in ("invert", "clear"):
            raise ValueError(f"selection_op takes invert or clear, got {mode!r}")
        if self.strands is None or len(self.strands) == 0:
            raise ToolError(NO_HAIR.format(tool="select"))
        if mode == "clear" and self.n_selected == 0:
            raise ToolError("select: nothing is selected")
        return EditOp("select", {"mode": mode})
