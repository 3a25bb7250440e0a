"""The strand view panel: the offscreen GPU renderer shown in a dearpygui raw texture.

Left drag orbits, right or middle drag pans, the wheel zooms
(:class:`~hairsketch.app.viewer.OrbitControl`); F frames the hair, R resets.
A frame is drawn only when the camera, the size or the hair changed; the
panel measures each frame (render, read back, upload) for the FPS figure.
While a drag moves the camera and full frames are slow (software GL), frames
are drawn without MSAA, with a level of detail (every k-th strand and every
j-th of its vertices, ``StrandRenderer.lod_step`` / ``lod_vstep``, and a coarse
bust) at half the size (``FAST_SCALE``), shown stretched from a texture of
their own; the full hair is drawn when the drag ends. New hair shows the
same way first (a fast frame), and in full on the next frame.
The hair's fake self-shadowing (:func:`bust_occlusion`, a CPU pass over all
vertices) runs on a thread, started once the frames that show new hair are drawn
(:meth:`StrandPanel.start_shading`): the hair appears unshaded at once (a fast frame when
full frames are slow) and shaded a moment later; the full frame after a fast one waits for it.
"""

from __future__ import annotations

import threading
import time

import dearpygui.dearpygui as dpg
import numpy as np

from hairsketch.app.camera import OrbitCamera
from hairsketch.app.input_queue import LEFT, MIDDLE, RIGHT, PointerTracker
from hairsketch.app.viewer import SLOW_FRAME_MS, OrbitControl
from hairsketch.core.strands import Strands

__all__ = ["FAST_SCALE", "StrandPanel"]

FAST_SCALE = 2  # fast frames (dragging, new hair on a slow renderer) are drawn at 1 / FAST_SCALE the size

_BUTTONS = {LEFT: 0, RIGHT: 1, MIDDLE: 2}  # input bits -> OrbitControl buttons


class StrandPanel:
    """``size`` = (width, height) screen pixels; ``samples`` MSAA samples (None: 4, or 0 on a
    software renderer, see :func:`~hairsketch.app.strand_gl.software_gl`)."""

    def __init__(self, parent, bust, size=(720, 640), samples: int | None = 4):
        self.bust = bust
        self.size = (int(size[0]), int(size[1]))
        home = OrbitCamera()
        self.control = OrbitControl(home, home)
        self.strands: Strands | None = None
        self.selection: np.ndarray | None = None
        """(S,) bool strands drawn highlighted, or None."""
        self._preview_changed = None
        self.previewing = False
        """A moved copy of the hair is shown (:meth:`preview`) instead of :attr:`strands`."""
        self.error: str | None = None
        self.frame_ms = 0.0
        """Smoothed milliseconds of a full (MSAA) frame: render, read back, upload."""
        self.fast_ms = 0.0
        """Milliseconds of the last aliased frame drawn while dragging."""
        self.frames = 0
        self.last_fast = False
        """Whether the last frame drawn was a fast one (level of detail, at 1 / FAST_SCALE the size)."""
        self._dirty = True
        self._smooth_pending = False
        self._fast_next = False  # new hair: one fast frame first (when full frames are slow)
        self._tracker = PointerTracker(LEFT | RIGHT | MIDDLE)
        self._occlusion: dict = {}
        self._pending: threading.Thread | None = None
        self._queued: threading.Thread | None = None  # the shading of new hair, not started yet
        self.renderer = None
        self._samples = samples
        self.group = dpg.add_group(parent=parent)
        self._make_texture()

    def _start_gl(self) -> bool:
        """Create the renderer on dearpygui's own GL context (current once the viewport is shown).

        Sharing that context (rather than a second, standalone one) keeps a
        single context current on the UI thread; after each frame the default
        framebuffer is bound again for dearpygui.
        """
        if self.renderer is not None or self.error is not None:
            return self.renderer is not None
        try:
            import moderngl

            from hairsketch.app.strand_gl import StrandRenderer, software_gl

            self.ctx = moderngl.create_context(require=330)
            samples = self._samples
            if samples is None:
                samples = 0 if software_gl(self.ctx) else 4
            self.renderer = StrandRenderer(self.ctx, self.size, samples=samples)
            self.renderer.set_bust(self.bust.vertices, self.bust.faces, self.bust.vertex_normals)
            self.ctx.screen.use()
            strands, self.strands = self.strands, None
            self.set_strands(strands, self.selection)
        except Exception as e:  # no GL 3.3: the app still sketches and builds
            self.error = f"GPU strand view unavailable: {e}"
            dpg.add_text(self.error, parent=self.group, color=(255, 120, 120), wrap=self.size[0])
        return self.renderer is not None

    def _make_texture(self) -> None:
        w, h = self.size
        sw, sh = -(-w // FAST_SCALE), -(-h // FAST_SCALE)
        old = (getattr(self, "texture", None), getattr(self, "fast_texture", None))
        # dynamic textures: uploaded when set, not every frame as a raw texture is (each 640 x 610 one
        # cost 6-8 ms of every window frame on llvmpipe); RGBA float buffers, filled in place
        self._buffer = np.zeros(w * h * 4, np.float32)
        self._fast_buffer = np.zeros(sw * sh * 4, np.float32)
        self._buffer[3::4] = self._fast_buffer[3::4] = 1.0  # opaque black until the first frame
        with dpg.texture_registry():
            self.texture = dpg.add_dynamic_texture(w, h, self._buffer)
            self.fast_texture = dpg.add_dynamic_texture(sw, sh, self._fast_buffer)
        if getattr(self, "image", None) is None:
            self.image = dpg.add_image(self.texture, parent=self.group, width=w, height=h)
        else:
            dpg.configure_item(self.image, texture_tag=self.texture, width=w, height=h)
        self._shown_texture = self.texture
        for tag in old:
            if tag is not None:
                dpg.delete_item(tag)
        self._dirty = True

    # -- content --------------------------------------------------------------------------
    def set_strands(self, strands: Strands | None, selection: np.ndarray | None = None) -> None:
        """Show ``strands`` (None: the bust alone), ``selection`` ((S,) bool) highlighted; shading
        follows from a thread (meanwhile the shading of the hair shown before, when it has the same
        strands, as after a deform)."""
        if strands is self.strands:
            self.set_selection(selection)
            if self.previewing:
                self.end_preview()
            return
        old = self.strands
        self.strands, self.selection, self.previewing = strands, selection, False
        if self.renderer is None:
            return
        occ = self._occlusion.get(id(strands)) if strands is not None else None
        interim = None
        if occ is None and strands is not None and old is not None:
            prev = self._occlusion.get(id(old))
            if prev is not None and np.array_equal(old.offsets, strands.offsets):
                interim = prev[1]
        self.renderer.set_strands(strands, interim if occ is None else occ[1], selection)
        self._dirty = True
        self._fast_next = strands is not None
        self._queued = None
        if strands is not None and occ is None and len(strands):  # starts once its first frame is drawn
            self._queued = threading.Thread(target=self._shade, args=(strands,), daemon=True)

    def start_shading(self) -> None:
        """Start the shading thread of the hair :meth:`set_strands` gave (the window calls it after
        each window frame: the frame that shows new hair does not share the CPU with it)."""
        t, self._queued = self._queued, None
        if t is not None:
            t.start()
            self._pending = t

    def set_selection(self, selection: np.ndarray | None) -> None:
        """Highlight ``selection`` ((S,) bool over the strands shown, or None)."""
        same = (selection is None and self.selection is None) or (
            selection is not None and self.selection is not None and np.array_equal(selection, self.selection)
        )
        if same:
            return
        self.selection = selection
        if self.renderer is not None:
            self.renderer.set_selection(selection)
            self._dirty = True

    def preview(self, strands: Strands, changed: np.ndarray | None = None) -> None:
        """Show ``strands``, a moved copy of :attr:`strands` (same offsets), during a drag; only the
        ``changed`` ((S,) bool) strands are uploaded. :meth:`end_preview` or the next
        :meth:`set_strands` ends it."""
        if self.renderer is None or self.strands is None:
            return
        self.renderer.update_points(strands, changed)
        self._preview_changed = changed
        self.previewing, self._dirty = True, True

    def end_preview(self) -> None:
        """Show :attr:`strands` again after a :meth:`preview` that was not recorded."""
        if self.previewing and self.renderer is not None and self.strands is not None:
            self.renderer.update_points(self.strands, self._preview_changed)
            self._dirty = True
        self.previewing = False

    def _shade(self, strands: Strands) -> None:
        from hairsketch.app.strand_gl import bust_occlusion

        occ = bust_occlusion(strands.points, self.bust)
        if len(self._occlusion) > 6:
            self._occlusion.pop(next(iter(self._occlusion)))
        self._occlusion[id(strands)] = (strands, occ)  # keeps strands alive, so the id stays unique

    @property
    def shading(self) -> bool:
        """Whether the shading thread is waiting to start or still running."""
        return self._queued is not None or (self._pending is not None and self._pending.is_alive())

    @property
    def needs_draw(self) -> bool:
        """Whether :meth:`draw` has a new frame to draw (a change, or finished shading)."""
        if self._smooth_pending and not self.control.dragging:
            return not self._wait_shade
        return self._dirty or (self._pending is not None and not self._pending.is_alive())

    @property
    def _wait_shade(self) -> bool:
        """The full frame after new hair's fast one waits for its shading (one full frame, shaded,
        rather than one before and one after: each is the slow kind)."""
        return self.shading and not self._dirty

    def wait_shading(self, timeout: float = 30.0) -> None:
        """Block until the shading thread is done, starting it first (tests and screenshots)."""
        self.start_shading()
        if self._pending is not None:
            self._pending.join(timeout)

    def set_camera(self, camera: OrbitCamera) -> None:
        self.control.camera = camera
        self._dirty = True

    def resize(self, size) -> None:
        size = (max(int(size[0]), 32), max(int(size[1]), 32))
        if size == self.size:
            return
        self.size = size
        if self.renderer is not None:
            self.renderer.resize(size)
        self._make_texture()

    # -- per frame ---------------------------------------------------------------------------
    def poll_mouse(self, samples, screen_origin) -> None:
        """Feed every pointer sample since the last frame (screen pixels) to the orbit control:
        a drag turns by the whole path the mouse went, whatever the frame rate."""
        if self.renderer is None:
            return
        x0, y0 = dpg.get_item_rect_min(self.image)
        hovered = dpg.is_item_hovered(self.image)
        w, h = self.size
        before = self.control.camera
        for what, x, y, bit in self._tracker.feed(
            samples, (screen_origin[0] + x0, screen_origin[1] + y0), lambda x, y: hovered
        ):
            if what == "press":
                self.control.press(_BUTTONS[bit], x, y)
            elif what == "drag":
                self.control.drag(x, y, h)
            else:
                self.control.drag(x, y, h)
                self.control.release()
                self._dirty = True  # the full frame once the drag ends
        self._dirty |= self.control.camera != before

    def scroll(self, steps: float) -> None:
        """Zoom toward the point under the mouse (when the mouse is over the view)."""
        if self.renderer is not None and dpg.is_item_hovered(self.image):
            x0, y0 = dpg.get_item_rect_min(self.image)
            mx, my = dpg.get_mouse_pos(local=False)
            self.control.scroll(steps, (mx - x0, my - y0), self.size)
            self._dirty = True

    def key(self, name: str) -> None:
        if name == "f" and self.strands is not None and len(self.strands):
            self.control.bounds = self.strands.bounds()  # on demand: not on the path that shows new hair
        self.control.key(name)
        self._dirty = True

    def draw(self, force: bool = False) -> bool:
        """Render and upload a frame when something changed; True when one was drawn."""
        if not self._start_gl():
            return False
        if self._pending is not None and not self._pending.is_alive():
            self._pending = None  # shading done (for these strands, or for ones shown before)
            cached = self._occlusion.get(id(self.strands)) if self.strands is not None else None
            if cached is not None:
                self.renderer.set_strands(self.strands, cached[1], self.selection)
                self._dirty = True
        if self._smooth_pending and not self.control.dragging and not self._wait_shade:
            self._dirty, self._smooth_pending = True, False  # the drag ended: the full hair
        if not (self._dirty or force):
            return False
        # dragging with slow full frames (software GL): fast frames, one full frame on release; new
        # hair likewise shows in a fast frame first, in full on the next frame
        moving = self.control.dragging or self.previewing or self._fast_next
        fast = moving and self.frame_ms > SLOW_FRAME_MS
        self._fast_next = False
        t = time.perf_counter()
        scale = FAST_SCALE if fast else 1
        self.renderer.render(self.control.camera, antialias=not fast, lod=fast, scale=scale)
        pixels = self.renderer.read()
        self.ctx.screen.use()
        buffer, texture = (self._fast_buffer, self.fast_texture) if fast else (self._buffer, self.texture)
        np.multiply(pixels.reshape(-1, 3), np.float32(1.0 / 255.0), out=buffer.reshape(-1, 4)[:, :3])
        dpg.set_value(texture, buffer)
        if texture != self._shown_texture:
            dpg.configure_item(self.image, texture_tag=texture)
            self._shown_texture = texture
        ms = (time.perf_counter() - t) * 1000.0
        if fast:
            self.fast_ms = ms
        else:
            self.frame_ms = ms if self.frames == 0 else 0.8 * self.frame_ms + 0.2 * ms
        self.frames += 1
        self.last_fast = fast
        self._dirty = False
        self._smooth_pending = fast  # the full frame follows once the drag ends (or at once: new hair)
        return True

    @property
    def fps(self) -> float:
        """Frames per second the view can draw (the smoothed cost of one frame)."""
        return 1000.0 / self.frame_ms if self.frame_ms > 0 else 0.0

    def release(self) -> None:
        if self.renderer is not None:
            self.renderer.release()
            self.renderer = None
