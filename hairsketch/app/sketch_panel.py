"""The sketch panel: a dearpygui drawlist over the bust and the current hair rendered in the current view.

The backdrop (bust and hair drawn by the CPU renderer, the hair on a
thread; optional orientation map of the last build, the mask in
translucent red with a solid outline) is one RGBA texture composited with
numpy; strokes are drawn as blue polylines with arrowheads at their tips.
Input goes to a :class:`~hairsketch.app.sketch_tools.SketchTools`; the
window records what it returns. The panel never touches the session.
"""

from __future__ import annotations

import threading
import time

import dearpygui.dearpygui as dpg
import numpy as np
from PIL import Image

from hairsketch.app.sketch_tools import ERASER_RADIUS, SKETCH_SIZE, SketchTools, arrowhead
from hairsketch.core.frame import View
from hairsketch.core.images import orientation_to_rgb
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.sketch import Sketch, fill_polygons

__all__ = ["SketchPanel", "compose_backdrop"]

MASK_RGB = np.array([230, 40, 40], np.float32)
STROKE_RGBA = (70, 150, 255, 255)
PREVIEW_RGBA = {
    "mask_add": (255, 80, 80, 255),
    "mask_sub": (255, 200, 60, 255),
    "stroke": (120, 190, 255, 255),
}
BACKDROP_SIZE = 512  # sketch pixels per texture pixel: SKETCH_SIZE / BACKDROP_SIZE
OVERLAY_GRID = 512
QUICK_SIZE = 256  # the bust drawn at once while the full backdrop renders


def compose_backdrop(
    bust_rgb: np.ndarray, sketch: Sketch | None, orientation: np.ndarray | None = None
) -> np.ndarray:
    """(S, S, 4) float32 RGBA in [0, 1]: the bust picture, the orientation map, the red mask.

    bust_rgb : (S, S, 3) uint8 (S a multiple of OVERLAY_GRID and of the orientation's side)
    orientation : (2, h, w) float or None, drawn where it is non-zero
    """
    s = bust_rgb.shape[0]
    rgb = bust_rgb.astype(np.float32)
    if orientation is not None:
        o = orientation_to_rgb(orientation).astype(np.float32)
        k = s // o.shape[0]
        o = o.repeat(k, 0).repeat(k, 1)
        on = np.any(o > 0, axis=2, keepdims=True)
        rgb = np.where(on, 0.15 * rgb + 0.85 * o, rgb)
    if sketch is not None and sketch.mask:
        g = OVERLAY_GRID / sketch.image_size[0]
        m = fill_polygons([p * g for p in sketch.mask], (OVERLAY_GRID, OVERLAY_GRID))
        edge = m & ~(np.roll(m, 1, 0) & np.roll(m, -1, 0) & np.roll(m, 1, 1) & np.roll(m, -1, 1))
        k = s // OVERLAY_GRID
        m, edge = (a.repeat(k, 0).repeat(k, 1)[..., None] for a in (m, edge))
        tint = 0.32 if orientation is None else 0.12
        rgb = np.where(m, (1 - tint) * rgb + tint * MASK_RGB, rgb)
        rgb = np.where(edge, MASK_RGB, rgb)
    out = np.ones((s, s, 4), np.float32)
    out[..., :3] = rgb / 255.0
    return out


class SketchPanel:
    """The drawlist, its texture and the tools; ``size`` is the panel side in screen pixels."""

    def __init__(self, parent, bust, size: int = 512):
        self.bust, self.size = bust, int(size)
        self.tools = SketchTools(panel_size=self.size)
        self.orientation: np.ndarray | None = None
        self.strands = None
        self.show_hair = True
        self._cache: dict = {}
        self._job: list | None = None
        self._shown_view: View | None = None
        self._down = False
        self._cursor: tuple | None = None
        with dpg.texture_registry():
            self.texture = dpg.add_dynamic_texture(
                BACKDROP_SIZE, BACKDROP_SIZE, np.zeros(BACKDROP_SIZE * BACKDROP_SIZE * 4, np.float32)
            )
        self.drawlist = dpg.add_drawlist(self.size, self.size, parent=parent)
        self.backdrop = dpg.draw_image(self.texture, (0, 0), (self.size, self.size), parent=self.drawlist)
        self.layer = dpg.add_draw_layer(parent=self.drawlist)

    # -- content -------------------------------------------------------------------------
    def bust_picture(self, view: View, size: int = BACKDROP_SIZE, strands=None) -> np.ndarray | None:
        """(BACKDROP_SIZE, BACKDROP_SIZE, 3) uint8 CPU render of the bust and ``strands`` in ``view``.

        Cached per view and hair. Pictures of ``size`` below BACKDROP_SIZE
        (quick, bust only) are drawn at once; full ones (supersampled) on a
        thread, and this returns None until that is done (:meth:`poll` shows
        it then).
        """
        key = (view, size, id(strands))
        hit = self._cache.get(key)
        if hit is not None:
            return hit[1]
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

    def poll(self) -> None:
        """Show a backdrop with hair that a thread finished (call once per frame)."""
        job = self._job
        if job is not None and job[1] is not None:
            self._job = None
            self._store(job[0], job[2], job[1])
            if job[0] == (self._shown_view, BACKDROP_SIZE, id(self.strands)):
                self.refresh()

    def wait_backdrop(self, timeout: float = 60.0) -> None:
        """Block until the backdrop thread is done (tests, screenshots), then show it."""
        t = time.perf_counter()
        while self._job is not None and self._job[1] is None and time.perf_counter() - t < timeout:
            time.sleep(0.02)
        self.poll()

    def show(
        self, sketch: Sketch | None, view: View, orientation: np.ndarray | None = None, strands=None
    ) -> None:
        """Show the session's sketch of ``view`` over the bust and the current hair ``strands``.

        orientation : the map to show under the sketch (or None)
        """
        self.tools.show(sketch, view)
        self.orientation = orientation
        self.strands = strands if self.show_hair else None
        self._shown_view = view
        self.refresh()

    def preview_view(self, view: View) -> None:
        """A quick low-resolution bust in ``view`` while a view slider moves (no sketch)."""
        self._shown_view = view
        dpg.set_value(self.texture, compose_backdrop(self.bust_picture(view, 128), None).reshape(-1))
        dpg.delete_item(self.layer, children_only=True)

    def refresh(self) -> None:
        """Recompose the texture and redraw the strokes from the tools' state."""
        view = self._shown_view or self.tools.view
        picture = self.bust_picture(view, strands=self.strands)
        if picture is None:  # being drawn on a thread: a quick bust meanwhile
            picture = self.bust_picture(view, QUICK_SIZE)
        photo = getattr(self, "photo", None)  # (rgb (S, S, 3) uint8 in the sketch frame, opacity)
        if photo is not None and photo[1] > 0:
            rgb, a = photo
            if rgb.shape != picture.shape:
                rgb = np.asarray(Image.fromarray(rgb).resize(picture.shape[1::-1], Image.Resampling.BILINEAR))
            picture = np.round(picture * (1 - a) + rgb * a).astype(np.uint8)
        img = compose_backdrop(picture, self.tools.shown, self.orientation)
        dpg.set_value(self.texture, img.reshape(-1))
        self.redraw()

    def redraw(self) -> None:
        """Redraw strokes, arrowheads and the gesture in progress (cheap: call while dragging)."""
        dpg.delete_item(self.layer, children_only=True)
        k = self.size / SKETCH_SIZE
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

    # -- input ---------------------------------------------------------------------------------
    def event(self, what: str, x: float, y: float) -> Sketch | None:
        """Feed one ``press`` / ``drag`` / ``release`` in panel pixels; returns a sketch to record."""
        self._cursor = (x, y)
        if what == "press":
            self.tools.press(x, y)
        elif what == "drag":
            self.tools.drag(x, y)
        else:
            new = self.tools.release(x, y)
            self.refresh()
            return new
        if self.tools.tool == "eraser":
            self.refresh()
        else:
            self.redraw()
        return None

    def poll_mouse(self) -> Sketch | None:
        """Turn the real mouse over the drawlist into events (called once per frame)."""
        x0, y0 = dpg.get_item_rect_min(self.drawlist)
        mx, my = dpg.get_mouse_pos(local=False)
        x, y = mx - x0, my - y0
        down = dpg.is_mouse_button_down(dpg.mvMouseButton_Left)
        inside = 0 <= x < self.size and 0 <= y < self.size
        if down and not self._down and inside and dpg.is_item_hovered(self.drawlist):
            self._down = True
            self.event("press", x, y)
        elif down and self._down:
            self.event("drag", x, y)
        elif not down and self._down:
            self._down = False
            return self.event("release", x, y)
        elif self.tools.tool == "eraser" and inside and self._cursor != (x, y):
            self._cursor = (x, y)
            self.redraw()
        return None

    def resize(self, size: int) -> None:
        size = int(size)
        if size == self.size or size < 64:
            return
        self.size = size
        self.tools.panel_size = size
        dpg.configure_item(self.drawlist, width=size, height=size)
        dpg.configure_item(self.backdrop, pmax=(size, size))
        self.redraw()
