"""The sketch panel: a dearpygui drawlist over the bust and the current hair rendered in the current view.

The backdrop (bust and hair drawn by the strand view's GPU renderer once its
GL context exists, :class:`~hairsketch.app.backdrop.GLBackdrop`, in a
fraction of a second on the UI thread (a build's new hair: in the frame after
the one that shows it in the strand view, ``show(defer=True)``, so the hair
shows first; a view change: at once); before that, or without GL, by the
CPU renderer, the hair on a thread; optional orientation map of the last build, the mask in
translucent red with a solid outline) is one RGBA texture composited with
numpy; strokes are drawn as blue polylines with arrowheads at their tips.
Input goes to a :class:`~hairsketch.app.sketch_tools.SketchTools`, or, while
an edit tool is active (:attr:`SketchPanel.editing`), to an
:class:`~hairsketch.app.edit_tools.EditTools`, whose gestures are drawn here
too, with the selected wisp's strands as orange lines (moving with a deform's
preview); the window records what either returns. While an imported photo's
alignment waits to be accepted (:attr:`SketchPanel.align`, an
:class:`~hairsketch.app.portrait_tool.AlignTool`), the panel shows the photo
warped by it with the face box, the landmarks and the bust's landmarks, and
input goes to it (drag moves, Shift+drag turns, wheel scales, Ctrl+wheel
turns). A portrait's root-to-tip map can be drawn over the sketch as short
lines (:attr:`SketchPanel.glyphs`, :func:`draw_glyphs`). The panel never
touches the session.
"""

from __future__ import annotations

import threading
import time

import dearpygui.dearpygui as dpg
import numpy as np
from PIL import Image

from hairsketch.app.edit_tools import IMAGE_SIZE, EditOp, EditTools
from hairsketch.app.input_queue import LEFT, PointerTracker
from hairsketch.app.sketch_tools import ERASER_RADIUS, SKETCH_SIZE, SketchTools, arrowhead
from hairsketch.core.frame import View
from hairsketch.core.images import orientation_to_rgb
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.sketch import Sketch, fill_polygons

__all__ = ["GLYPH_STEP", "SketchPanel", "compose_backdrop", "draw_glyphs"]

MASK_RGB = np.array([230, 40, 40], np.float32)
STROKE_RGBA = (70, 150, 255, 255)
PREVIEW_RGBA = {
    "mask_add": (255, 80, 80, 255),
    "mask_sub": (255, 200, 60, 255),
    "stroke": (120, 190, 255, 255),
}
EDIT_RGBA = {
    "cut": (255, 90, 90, 255),
    "trim": (255, 200, 60, 255),
    "select": (255, 150, 40, 110),
    "select_stroke": (120, 230, 140, 255),
    "deform": (255, 255, 255, 230),
}
WISP_RGBA = (255, 140, 30, 150)
WISP_LINES = 240  # most selected strands drawn over the sketch
WISP_POINTS = 16  # most vertices per drawn strand
BACKDROP_SIZE = 512  # sketch pixels per texture pixel: SKETCH_SIZE / BACKDROP_SIZE
OVERLAY_GRID = 512
QUICK_SIZE = 256  # the bust drawn at once while the full backdrop renders
GLYPH_STEP = 4  # network pixels between orientation glyphs
BOX_RGBA = (90, 255, 120, 255)
LANDMARK_RGBA = (255, 230, 60, 255)
TARGET_RGBA = (80, 220, 255, 255)


_MASKS: dict = {}


def _mask_layers(sketch: Sketch, size: int, tint: float) -> tuple[np.ndarray, np.ndarray]:
    """The red mask over a (size, size) picture as one multiply-add, ``rgb * scale + offset`` in
    [0, 1]: scale (size, size, 1) and offset (size, size, 3) float32, the mask tinted by ``tint``
    with a solid outline (OVERLAY_GRID cells); kept for the last few masks (the mask is filled once
    per change, not once per backdrop)."""
    key = (
        tuple(sketch.image_size),
        tuple(np.asarray(p, np.float64).tobytes() for p in sketch.mask),
        int(size),
        float(tint),
    )
    hit = _MASKS.get(key)
    if hit is not None:
        return hit
    g = OVERLAY_GRID / sketch.image_size[0]
    m = fill_polygons([p * g for p in sketch.mask], (OVERLAY_GRID, OVERLAY_GRID))
    edge = m & ~(np.roll(m, 1, 0) & np.roll(m, -1, 0) & np.roll(m, 1, 1) & np.roll(m, -1, 1))
    k = size // OVERLAY_GRID
    m, edge = (a.repeat(k, 0).repeat(k, 1)[..., None] for a in (m, edge))
    scale = np.where(edge, 0.0, np.where(m, 1.0 - tint, 1.0)) / 255.0
    offset = np.where(edge, MASK_RGB, np.where(m, tint * MASK_RGB, 0.0)) / 255.0
    if len(_MASKS) > 8:
        _MASKS.pop(next(iter(_MASKS)))
    _MASKS[key] = (scale.astype(np.float32), offset.astype(np.float32))
    return _MASKS[key]


def compose_backdrop(
    bust_rgb: np.ndarray, sketch: Sketch | None, orientation: np.ndarray | None = None, light: bool = False
) -> np.ndarray:
    """(S, S, 4) float32 RGBA in [0, 1]: the bust picture, the orientation map, the red mask
    (a lighter tint with ``light``, e.g. under glyphs).

    bust_rgb : (S, S, 3) uint8 (S a multiple of OVERLAY_GRID and of the orientation's side)
    orientation : (2, h, w) float or None, drawn where it is non-zero
    """
    s = bust_rgb.shape[0]
    rgb = bust_rgb
    if orientation is not None:
        o = orientation_to_rgb(orientation).astype(np.float32)
        k = s // o.shape[0]
        o = o.repeat(k, 0).repeat(k, 1)
        on = np.any(o > 0, axis=2, keepdims=True)
        rgb = np.where(on, 0.15 * rgb.astype(np.float32) + 0.85 * o, rgb.astype(np.float32))
    out = np.empty((s, s, 4), np.float32)
    out[..., 3] = 1.0
    if sketch is not None and sketch.mask:
        scale, offset = _mask_layers(sketch, s, 0.32 if orientation is None and not light else 0.12)
        np.multiply(rgb, scale, out=out[..., :3])
        out[..., :3] += offset
    else:
        np.multiply(rgb, np.float32(1.0 / 255.0), out=out[..., :3])
    return out


def draw_glyphs(rgb: np.ndarray, orientation: np.ndarray, step: int = GLYPH_STEP) -> np.ndarray:
    """(S, S, 3) uint8: ``rgb`` with the root-to-tip map ``orientation`` (2, n, n), world x,
    y-up, drawn as one short line per ``step`` x ``step`` cell (its mean direction, where the
    cell has any), coloured as :func:`orientation_to_rgb`, a white dot at the tip end."""
    from PIL import ImageDraw

    o = np.asarray(orientation, np.float64)
    n, s = o.shape[-1], rgb.shape[0]
    m = n // step
    cell = o[:, : m * step, : m * step].reshape(2, m, step, m, step).sum((2, 4))
    norm = np.hypot(cell[0], cell[1])
    colours = orientation_to_rgb(np.where(norm > 0, cell / np.maximum(norm, 1e-9), 0.0).astype(np.float32))
    img = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(img)
    k = s / n
    half = 0.42 * step * k
    for r, c in zip(*np.nonzero(norm > 1e-6), strict=True):
        d = np.array([cell[0, r, c], -cell[1, r, c]]) / norm[r, c]  # image axes, y down
        centre = (np.array([c, r]) + 0.5) * step * k
        a, b = centre - d * half, centre + d * half
        colour = tuple(int(v) for v in colours[r, c])
        draw.line([tuple(a), tuple(b)], fill=(0, 0, 0), width=4)
        draw.line([tuple(a), tuple(b)], fill=colour, width=2)
        draw.ellipse([b[0] - 1.8, b[1] - 1.8, b[0] + 1.8, b[1] + 1.8], fill=(255, 255, 255))
    return np.asarray(img)


class SketchPanel:
    """The drawlist, its texture and the tools; ``size`` is the panel side in screen pixels."""

    def __init__(self, parent, bust, size: int = 512):
        self.bust, self.size = bust, int(size)
        self.tools = SketchTools(panel_size=self.size)
        self.edit = EditTools(panel_size=self.size)
        self.editing = False
        """Input goes to :attr:`edit` (an edit tool is active) instead of :attr:`tools`."""
        self._wisp: tuple | None = None  # (key, strand index drawn, their vertex rows)
        self.orientation: np.ndarray | None = None
        self.strands = None
        self.show_hair = True
        self.gl = None
        """A :class:`~hairsketch.app.backdrop.GLBackdrop` once the GL context exists (else CPU)."""
        self._cache: dict = {}
        self._job: list | None = None
        self._deferred = False  # show(defer=True) left the backdrop of new hair to the next poll
        self._outline_of: tuple = (None, None, None)  # (strands, view, their outline): _outline's last
        self._shown_view: View | None = None
        self._tracker = PointerTracker(LEFT)
        self._cursor: tuple | None = None
        with dpg.texture_registry():
            self.texture = dpg.add_dynamic_texture(
                BACKDROP_SIZE, BACKDROP_SIZE, np.zeros(BACKDROP_SIZE * BACKDROP_SIZE * 4, np.float32)
            )
        self.drawlist = dpg.add_drawlist(self.size, self.size, parent=parent)
        self.backdrop = dpg.draw_image(self.texture, (0, 0), (self.size, self.size), parent=self.drawlist)
        self.layer = dpg.add_draw_layer(parent=self.drawlist)
        self.warn_layer = dpg.add_draw_layer(parent=self.drawlist)
        self.warnings: list[str] = []
        self.align = None
        """An :class:`~hairsketch.app.portrait_tool.AlignTool` while a photo's alignment waits to be
        accepted (input goes to it), else None; :attr:`align_rgb` is its photo (H, W, 3) uint8."""
        self.align_rgb: np.ndarray | None = None
        self.align_opacity = 0.6
        self.glyphs: np.ndarray | None = None
        """(2, 128, 128) root-to-tip map drawn over the sketch as short lines (a portrait's), or None."""

    # -- content -------------------------------------------------------------------------
    def bust_picture(self, view: View, size: int = BACKDROP_SIZE, strands=None) -> np.ndarray | None:
        """(BACKDROP_SIZE, BACKDROP_SIZE, 3) uint8 CPU render of the bust and ``strands`` in ``view``.

        Cached per view and hair. Pictures of ``size`` below BACKDROP_SIZE
        (quick, bust only) are drawn at once; full ones (supersampled) on a
        thread, and this returns None until that is done (:meth:`poll` shows
        it then).
        """
        if self.gl is not None:  # the GPU draws it at once, hair and all
            size = BACKDROP_SIZE
        key = (view, size, id(strands))
        hit = self._cache.get(key)
        if hit is not None:
            return hit[1]
        if self.gl is not None:
            self._store(key, strands, self.gl.picture(view, strands))
            return self._cache[key][1]
        if size < BACKDROP_SIZE:
            self._store(key, None, self._render(view, size, None, 1))
            return self._cache[key][1]
        if self._job is None or self._job[0] != key:
            job = [key, None, strands]

            def work():
                job[1] = self._render(view, size, strands, 2)

            threading.Thread(target=work, daemon=True).start()
            self._job = job
        return None

    def _render(self, view, size, strands, supersample) -> np.ndarray:
        img = render(strands, self.bust, view, RenderConfig(size=size, supersample=supersample))
        k = BACKDROP_SIZE // size
        return img.repeat(k, 0).repeat(k, 1)

    def _store(self, key, strands, img) -> None:
        if len(self._cache) > 12:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = (strands, img)  # holds strands, so its id stays unique

    def use_gl(self, backdrop) -> None:
        """Draw backdrops with ``backdrop`` (a GLBackdrop) from now on, and show one now."""
        self.gl = backdrop
        self._cache.clear()
        self._job = None
        self.refresh()

    def poll(self) -> bool:
        """Show a backdrop that :meth:`show` deferred, or one with hair that a thread finished
        (call once per frame); True when the backdrop was drawn again."""
        if self._deferred:
            self.refresh()
            return True
        job = self._job
        if job is not None and job[1] is not None:
            self._job = None
            self._store(job[0], job[2], job[1])
            if job[0] == (self._shown_view, BACKDROP_SIZE, id(self.strands)):
                self.refresh()
                return True
        return False

    @property
    def rendering(self) -> bool:
        """Whether a backdrop is being drawn on a thread."""
        return self._job is not None and self._job[1] is None

    @property
    def deferred(self) -> bool:
        """Whether the backdrop shown is older than the hair (:meth:`show` left it to the next poll)."""
        return self._deferred

    @property
    def needs_poll(self) -> bool:
        """Whether :meth:`poll` has a backdrop to draw (deferred) or a finished one to show."""
        return self._deferred or (self._job is not None and self._job[1] is not None)

    def wait_backdrop(self, timeout: float = 60.0) -> None:
        """Block until the backdrop thread is done (tests, screenshots), then show it."""
        t = time.perf_counter()
        while self._job is not None and self._job[1] is None and time.perf_counter() - t < timeout:
            time.sleep(0.02)
        self.poll()

    def show(
        self,
        sketch: Sketch | None,
        view: View,
        orientation: np.ndarray | None = None,
        strands=None,
        selection: np.ndarray | None = None,
        defer: bool = False,
        stale: bool = False,
    ) -> None:
        """Show the session's sketch of ``view`` over the bust and the current hair ``strands``.

        orientation : the map to show under the sketch (or None)
        selection : (S,) bool selected strands (the edit tools' wisp), or None
        defer : new hair whose backdrop is not drawn yet is drawn by the next :meth:`poll`, and the
            strokes now (a build's result: the strand view shows the hair first, in this frame)
        stale : the sketch's mask predates the hair (``Session.sketch_is_stale``): the hair's
            outline is shown as the mask instead (sketch_tools)
        """
        outlined = sketch is None or not sketch.mask or stale
        self.tools.show(sketch, view, self._outline(strands, view) if outlined else None, stale)
        self.edit.show(strands, selection, view)
        self.orientation = orientation
        self.strands = strands if self.show_hair else None
        self._shown_view = view
        if defer and self.gl is not None and (view, BACKDROP_SIZE, id(self.strands)) not in self._cache:
            self._deferred = True
            self.redraw()
            return
        self.refresh()

    def _outline(self, strands, view: View) -> np.ndarray | None:
        """The hair's outline in ``view`` at the networks' 128 px (None without hair), kept for the
        last hair and view: a view with no mask of its own starts from it (sketch_tools). 0.15 s
        for 12,000 strands on this machine's CPU, 0.33 s at the tools' 256 px mask grid."""
        if strands is None or len(strands) == 0:
            return None
        last, last_view, outline = self._outline_of
        if last is not strands or last_view != view:
            from hairsketch.pipeline import hair_outline

            outline = hair_outline(strands, view, self.bust)
            self._outline_of = (strands, view, outline)
        return outline

    def preview_view(self, view: View) -> None:
        """A quick low-resolution bust in ``view`` while a view slider moves (no sketch)."""
        self._shown_view = view
        dpg.set_value(self.texture, compose_backdrop(self.bust_picture(view, 128), None).reshape(-1))
        dpg.delete_item(self.layer, children_only=True)

    def refresh(self) -> None:
        """Recompose the texture and redraw the strokes from the tools' state."""
        self._deferred = False
        view = self._shown_view or self.tools.view
        picture = self.bust_picture(view, strands=self.strands)
        if picture is None:  # being drawn on a thread: a quick bust meanwhile
            picture = self.bust_picture(view, QUICK_SIZE)
        photo = getattr(self, "photo", None)  # (rgb (S, S, 3) uint8 in the sketch frame, opacity)
        if self.align is not None and self.align_rgb is not None:
            from hairsketch.tools.portrait.align import warp

            photo = (warp(self.align_rgb, self.align.alignment, BACKDROP_SIZE)[0], self.align_opacity)
        if photo is not None and photo[1] > 0:
            rgb, a = photo
            if rgb.shape != picture.shape:
                rgb = np.asarray(Image.fromarray(rgb).resize(picture.shape[1::-1], Image.Resampling.BILINEAR))
            picture = np.round(picture * (1 - a) + rgb * a).astype(np.uint8)
        if self.editing or self.align is not None:  # the hair or the photo itself: nothing over it
            img = compose_backdrop(picture, None)
        else:
            img = compose_backdrop(picture, self.tools.shown, self.orientation, self.glyphs is not None)
            if self.glyphs is not None:  # over the mask's tint, so they read
                rgb = np.round(img[..., :3] * 255).astype(np.uint8)
                img[..., :3] = draw_glyphs(rgb, self.glyphs) / np.float32(255.0)
        dpg.set_value(self.texture, img.reshape(-1))
        self.redraw()

    def set_warnings(self, notes: list[str]) -> None:
        """Show ``notes`` (see :mod:`~hairsketch.app.sketch_checks`) in yellow at the panel's top."""
        if list(notes) == self.warnings:
            return
        self.warnings = list(notes)
        dpg.delete_item(self.warn_layer, children_only=True)
        for i, text in enumerate(self.warnings):
            y = 6 + 20 * i
            dpg.draw_rectangle(
                (4, y - 2),
                (12 + 7.6 * len(text), y + 17),
                color=(0, 0, 0, 0),
                fill=(20, 20, 20, 190),
                parent=self.warn_layer,
            )
            dpg.draw_text((8, y), text, color=(255, 210, 90, 255), size=15, parent=self.warn_layer)

    def redraw(self) -> None:
        """Redraw strokes, arrowheads and the gesture in progress (cheap: call while dragging)."""
        dpg.delete_item(self.layer, children_only=True)
        k = self.size / SKETCH_SIZE
        if self.align is not None:
            self._draw_align()
            return
        if self.editing:
            self._draw_edit(k)
            return
        for s in self.tools.shown.strokes:
            pts = s * k
            dpg.draw_polyline(pts.tolist(), color=STROKE_RGBA, thickness=2.5, parent=self.layer)
            head = arrowhead(pts, 11.0)
            if head is not None:
                dpg.draw_triangle(*head.tolist(), color=STROKE_RGBA, fill=STROKE_RGBA, parent=self.layer)
        pre = self.tools.preview * k
        tool = self.tools.tool
        if len(pre) >= 2 and tool in PREVIEW_RGBA:
            closed = tool != "stroke"
            dpg.draw_polyline(
                pre.tolist(), color=PREVIEW_RGBA[tool], thickness=2, closed=closed, parent=self.layer
            )
        if tool == "eraser" and self._cursor is not None:
            dpg.draw_circle(
                self._cursor, ERASER_RADIUS * k, color=(255, 255, 255, 200), thickness=1.5, parent=self.layer
            )

    def _draw_align(self) -> None:
        """The face box and landmarks moved with the photo, and the bust's landmarks (crosses)."""
        self.align.panel_size = self.size
        ov = self.align.overlay()
        if ov["box"] is not None:
            dpg.draw_polygon(
                [*ov["box"].tolist(), ov["box"][0].tolist()], color=BOX_RGBA, thickness=3, parent=self.layer
            )
        if ov["landmarks"] is not None:
            for p in ov["landmarks"]:
                dpg.draw_circle(p.tolist(), 4.5, color=(0, 0, 0, 255), fill=LANDMARK_RGBA, parent=self.layer)
        for x, y in ov["target"]:  # over the landmarks: where each should land
            for a, b in (((x - 7, y), (x + 7, y)), ((x, y - 7), (x, y + 7))):
                dpg.draw_line(a, b, color=TARGET_RGBA, thickness=1.5, parent=self.layer)

    def align_event(self, what: str, x: float, y: float, rotate: bool = False, redraw: bool = True) -> None:
        """One ``press`` / ``drag`` / ``release`` (panel pixels) to the alignment; the photo is redrawn."""
        a = self.align
        if a is None:
            return
        a.panel_size = self.size
        if what == "press":
            a.press(x, y, rotate)
        elif what == "drag":
            a.drag(x, y)
        else:
            a.release(x, y)
        if redraw:
            self.refresh()

    def align_wheel(self, steps: float, x: float, y: float, rotate: bool = False) -> None:
        """Wheel ``steps`` at panel pixel ``(x, y)`` to the alignment (scale; ``rotate``: turn)."""
        if self.align is not None:
            self.align.panel_size = self.size
            self.align.wheel(steps, x, y, rotate)
            self.refresh()

    def scroll(self, steps: float) -> None:
        """The mouse wheel over the panel: scales (Ctrl: turns) the photo being aligned."""
        if self.align is None or not dpg.is_item_hovered(self.drawlist):
            return
        x0, y0 = dpg.get_item_rect_min(self.drawlist)
        mx, my = dpg.get_mouse_pos(local=False)
        self.align_wheel(steps, mx - x0, my - y0, _modifier_mode() == "subtract")

    def set_editing(self, on: bool) -> None:
        """Route input to the edit tools (True) or the sketch tools; the sketch is hidden while editing."""
        if bool(on) != self.editing:
            self.editing = bool(on)
            self.edit.cancel()
            self.refresh()

    def _draw_edit(self, k: float) -> None:
        """The selected wisp (moved by a deform in progress), the gesture, the brush or handle."""
        e = self.edit
        for line in self.wisp_lines(e.preview_strands):
            dpg.draw_polyline((line * k).tolist(), color=WISP_RGBA, thickness=1.5, parent=self.layer)
        pre, rgba = e.preview * k, EDIT_RGBA.get(e.tool)
        if e.tool == "select" and len(pre):
            width = 2 * e.brush * k
            if len(pre) == 1:
                dpg.draw_circle(pre[0].tolist(), width / 2, color=rgba, fill=rgba, parent=self.layer)
            else:
                dpg.draw_polyline(pre.tolist(), color=rgba, thickness=width, parent=self.layer)
        elif e.tool == "deform" and len(pre):
            ring = (255, 255, 255, 150)
            dpg.draw_circle(pre[0].tolist(), e.radius * k, color=ring, thickness=1.5, parent=self.layer)
            if len(pre) == 2:
                dpg.draw_arrow(pre[1].tolist(), pre[0].tolist(), color=rgba, thickness=2.5, parent=self.layer)
        elif len(pre) >= 2 and rgba is not None:
            closed = e.tool == "trim"
            dpg.draw_polyline(pre.tolist(), color=rgba, thickness=2.5, closed=closed, parent=self.layer)
        if self._cursor is not None and not e.active and e.tool in ("select", "deform"):
            r = (e.brush if e.tool == "select" else e.radius) * k
            dpg.draw_circle(self._cursor, r, color=(255, 255, 255, 160), thickness=1.2, parent=self.layer)

    def wisp_lines(self, moved=None) -> list[np.ndarray]:
        """(m, 2) sketch-pixel polylines of up to WISP_LINES selected strands in the current view.

        moved : a deformed copy of the hair (same strands) to draw instead, or None
        """
        e = self.edit
        if e.strands is None or e.selection is None or not e.selection.any():
            return []
        key = (id(e.strands), id(e.selection), e.view)
        if self._wisp is None or self._wisp[0] != key:
            idx = np.flatnonzero(e.selection)
            if len(idx) > WISP_LINES:
                idx = idx[np.linspace(0, len(idx) - 1, WISP_LINES).round().astype(int)]
            counts = e.strands.counts[idx]
            picks = [
                e.strands.offsets[i]
                + np.unique(np.linspace(0, c - 1, min(c, WISP_POINTS)).round().astype(int))
                for i, c in zip(idx, counts, strict=True)
            ]
            self._wisp = (key, picks)
        from hairsketch.tools.project import project_points

        points = (e.strands if moved is None else moved).points
        rows = self._wisp[1]
        if not rows:
            return []
        xy, _ = project_points(points[np.concatenate(rows)], e.view, IMAGE_SIZE)
        return np.split(xy, np.cumsum([len(r) for r in rows])[:-1])

    # -- input ---------------------------------------------------------------------------------
    def event(self, what: str, x: float, y: float, mode: str | None = None) -> Sketch | EditOp | None:
        """Feed one ``press`` / ``drag`` / ``release`` in panel pixels; returns a sketch or, with an
        edit tool, an :class:`EditOp` to record. ``mode``: the selection mode of a press (add,
        subtract; Shift / Ctrl), or ``"rotate"`` for a press that turns the photo being aligned.
        An edit tool's ToolError passes through, the gesture dropped."""
        if self.align is not None:
            self.align_event(what, x, y, mode in ("rotate", "add"))
            return None
        if self.editing:
            self._cursor = (x, y)
            return self._edit_event(what, x, y, mode)
        new = self._feed(what, x, y)
        if what == "release":
            self.refresh()
            return new
        if self.tools.tool == "eraser":
            self.refresh()
        else:
            self.redraw()
        return None

    def _edit_event(self, what: str, x: float, y: float, mode: str | None, redraw: bool = True):
        """One event to the edit tools; a release returns the :class:`EditOp` to record."""
        e = self.edit
        try:
            if what == "press":
                e.press(x, y, mode)
            elif what == "drag":
                e.drag(x, y)
            else:
                return e.release(x, y)
        except Exception:
            e.cancel()
            raise
        finally:
            if redraw:
                self.redraw()
        return None

    def _feed(self, what: str, x: float, y: float) -> Sketch | None:
        """One event to the sketch tools (no redraw); a release returns the sketch to record."""
        self._cursor = (x, y)
        if what == "press":
            self.tools.press(x, y)
        elif what == "drag":
            self.tools.drag(x, y)
        else:
            return self.tools.release(x, y)
        return None

    def poll_mouse(self, samples, screen_origin) -> list[Sketch | EditOp]:
        """Feed every pointer sample since the last frame (screen pixels; ``screen_origin``
        is the window's) to the tools, in order; returns the sketches to record, in order.

        Strokes keep their shape at any frame rate: each sample is a drag event,
        and the strokes are redrawn once at the end.
        """
        x0, y0 = dpg.get_item_rect_min(self.drawlist)
        origin = (screen_origin[0] + x0, screen_origin[1] + y0)
        hovered = dpg.is_item_hovered(self.drawlist)

        def inside(x, y):
            return hovered and 0 <= x < self.size and 0 <= y < self.size

        out = []
        events = self._tracker.feed(samples, origin, inside)
        if self.align is not None:
            for what, x, y, _ in events:
                rotate = what == "press" and _modifier_mode() == "add"  # Shift+drag turns
                self.align_event(what, x, y, rotate, redraw=False)
            if events:
                self.refresh()
            return out
        if self.editing:
            try:
                for what, x, y, _ in events:
                    mode = _modifier_mode() if what == "press" else None
                    self._cursor = (x, y)
                    new = self._edit_event(what, x, y, mode, redraw=False)
                    if new is not None:
                        out.append(new)
            finally:
                if events:
                    self.redraw()
            if not events and samples:  # the brush or handle ring follows the pointer
                x, y = samples[-1].x - origin[0], samples[-1].y - origin[1]
                cursor = (x, y) if 0 <= x < self.size and 0 <= y < self.size else None
                if cursor != self._cursor:
                    self._cursor = cursor
                    self.redraw()
            return out
        for what, x, y, _ in events:
            new = self._feed(what, x, y)
            if new is not None:
                out.append(new)
        if events and self.tools.tool == "eraser":
            self.refresh()
        elif events:
            self.redraw()
        elif samples and self.tools.tool == "eraser":
            x, y = samples[-1].x - origin[0], samples[-1].y - origin[1]
            if 0 <= x < self.size and 0 <= y < self.size and self._cursor != (x, y):
                self._cursor = (x, y)
                self.redraw()
        return out

    def resize(self, size: int) -> None:
        size = int(size)
        if size == self.size or size < 64:
            return
        self.size = size
        self.tools.panel_size = size
        self.edit.panel_size = size
        dpg.configure_item(self.drawlist, width=size, height=size)
        dpg.configure_item(self.backdrop, pmax=(size, size))
        self.redraw()


def _modifier_mode() -> str | None:
    """The selection mode the held keys ask for: Shift adds, Ctrl subtracts, neither: None."""
    if dpg.is_key_down(dpg.mvKey_LShift) or dpg.is_key_down(dpg.mvKey_RShift):
        return "add"
    if dpg.is_key_down(dpg.mvKey_LControl) or dpg.is_key_down(dpg.mvKey_RControl):
        return "subtract"
    return None
