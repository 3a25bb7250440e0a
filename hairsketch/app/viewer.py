"""``hairsketch view FILE``: a glfw window showing strands on the bust with an orbit camera.

Mouse: left drag orbits, right or middle drag pans, the wheel zooms.
Keys: F frames the hair, R resets the camera, Esc quits. The title shows the
file, the strand count and the frame rate of the last frame. The window only
redraws when the view changes; while dragging, if MSAA frames are slow (a
software renderer), frames are drawn without MSAA and one MSAA frame follows
when the mouse rests.

The mouse handling is :class:`OrbitControl`, a small state machine fed by
events (press, drag, release, scroll, key) that returns new cameras, so it is
tested without a window.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from hairsketch.app.camera import OrbitCamera
from hairsketch.core.strands import Strands

__all__ = ["OrbitControl", "load_for_view", "run_viewer", "viewer_control"]

ORBIT_DEG_PER_PX = 0.4
ZOOM_PER_WHEEL_STEP = 1.15
SLOW_FRAME_MS = 60.0  # MSAA frames slower than this are skipped while dragging


def load_for_view(path) -> Strands:
    """The strands of a strands file (any format ``load_strands`` reads) or of a ``.hairsession``.

    Raises ValueError (naming the file) when it cannot be read or holds no strands.
    """
    path = Path(path)
    if path.suffix.lower() == ".hairsession":
        try:
            from hairsketch.session.session import Session
        except ImportError as e:
            raise ValueError(f"{path}: cannot open .hairsession files here ({e})") from None
        if not path.is_file():
            raise ValueError(f"{path}: no such file")
        strands = Session.load(path).state.strands
        if strands is None:
            raise ValueError(f"{path}: no strands at the session's cursor (nothing was built)")
        return strands
    from hairsketch.strands.io import load_strands

    return load_strands(path)


@dataclass
class OrbitControl:
    """Turns mouse and key events into cameras. ``drag`` needs a ``press`` first.

    Buttons: 0 left (orbit), 1 right and 2 middle (pan). Coordinates are window
    pixels, y down; ``height`` is the viewport height used to scale pans.
    """

    camera: OrbitCamera
    home: OrbitCamera
    bounds: object = None
    _button: int | None = None
    _last: tuple = (0.0, 0.0)

    def press(self, button: int, x: float, y: float) -> None:
        self._button, self._last = button, (x, y)

    def release(self) -> None:
        self._button = None

    @property
    def dragging(self) -> bool:
        return self._button is not None

    def drag(self, x: float, y: float, height: float) -> OrbitCamera:
        if self._button is None:
            return self.camera
        dx, dy = x - self._last[0], y - self._last[1]
        self._last = (x, y)
        if self._button == 0:
            # drag right: the head turns right (eye moves left); drag down: look from above
            self.camera = self.camera.orbit(-dx * ORBIT_DEG_PER_PX, dy * ORBIT_DEG_PER_PX)
        else:
            self.camera = self.camera.pan(dx / max(height, 1.0), -dy / max(height, 1.0))
        return self.camera

    def scroll(self, steps: float, at=None, size=None) -> OrbitCamera:
        """Zoom by ``steps`` wheel steps, toward the window pixel ``at`` = (x, y) of a
        ``size`` = (width, height) viewport when given (else toward the target)."""
        factor = ZOOM_PER_WHEEL_STEP**steps
        if at is None or size is None:
            self.camera = self.camera.zoom(factor)
        else:
            self.camera = self.camera.zoom_toward(factor, at[0], at[1], size)
        return self.camera

    def key(self, name: str) -> OrbitCamera:
        """``"f"`` frames ``bounds`` (keeping the orientation), ``"r"`` goes back home."""
        if name == "f" and self.bounds is not None:
            self.camera = self.camera.fit(self.bounds)
        elif name == "r":
            self.camera = self.home
        return self.camera


def viewer_control(strands: Strands) -> OrbitControl:
    """The viewer's orbit control at the home camera; F frames ``strands``' bounding box."""
    home = OrbitCamera()
    return OrbitControl(home, home, strands.bounds() if len(strands) else None)


def run_viewer(path, size=(1280, 800), samples: int = 4, max_frames: int | None = None) -> int:
    """Open a window on the strands of ``path`` and run until closed (or ``max_frames`` drawn).

    returns : the number of frames drawn. Raises ValueError for a bad file,
    RuntimeError when no window can be opened (no display, no GL 3.3).
    """
    strands = load_for_view(path)
    import glfw
    import moderngl

    from hairsketch.app.strand_gl import StrandRenderer, bust_occlusion
    from hairsketch.core.bust import Bust

    glfw.ERROR_REPORTING = "ignore"  # failures are reported below, in one line
    if not glfw.init():
        why = (glfw.get_error()[1] or b"").decode(errors="replace") or "unknown error"
        raise RuntimeError(f"cannot open a window: {why} (run on a desktop, or under xvfb-run)")
    try:
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        title = f"{Path(path).name} - {len(strands)} strands"
        window = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
        if not window:
            why = (glfw.get_error()[1] or b"").decode(errors="replace")
            raise RuntimeError(
                f"cannot open a GL 3.3 core window: {why} (needs a GPU driver or libgl1-mesa-dri)"
            )
        glfw.make_context_current(window)
        glfw.swap_interval(1 if max_frames is None else 0)
        ctx = moderngl.create_context()
        renderer = StrandRenderer(ctx, glfw.get_framebuffer_size(window), samples=samples)
        bust = Bust.default()
        renderer.set_bust(bust.vertices, bust.faces, bust.vertex_normals)
        renderer.set_strands(strands, bust_occlusion(strands.points, bust))
        control = viewer_control(strands)
        _connect(window, control, glfw)
        frames, drawn, smooth_ms = 0, None, 0.0
        while not glfw.window_should_close(window) and (max_frames is None or frames < max_frames):
            fb = glfw.get_framebuffer_size(window)
            state = (control.camera, fb)
            if fb[0] > 0 and fb[1] > 0 and (state != drawn or max_frames is not None):
                # moving and MSAA is slow (software GL): fast aliased frames, then one smooth frame
                moving = drawn is not None and state[0] != drawn[0] and control.dragging
                fast = moving and smooth_ms > SLOW_FRAME_MS
                t = time.perf_counter()
                renderer.resize(fb)
                renderer.render(control.camera, antialias=not fast)
                renderer.blit()
                glfw.swap_buffers(window)
                ms = (time.perf_counter() - t) * 1000
                smooth_ms = smooth_ms if fast else ms
                frames, drawn = frames + 1, state
                mode = "fast" if fast else f"{renderer.samples}x MSAA" if renderer.samples else "no MSAA"
                glfw.set_window_title(window, f"{title} - {1000 / max(ms, 1e-3):.1f} fps ({mode})")
                if fast:  # come back for the smooth frame once the mouse rests
                    drawn = (None, fb)
                    glfw.poll_events()
                    continue
            if max_frames is None:
                glfw.wait_events_timeout(0.1)
            else:
                glfw.poll_events()
        renderer.release()
        glfw.destroy_window(window)
        return frames
    finally:
        glfw.terminate()


def _connect(window, control: OrbitControl, glfw) -> None:
    """Feed glfw's mouse, wheel and key callbacks into ``control``."""
    buttons = {glfw.MOUSE_BUTTON_LEFT: 0, glfw.MOUSE_BUTTON_RIGHT: 1, glfw.MOUSE_BUTTON_MIDDLE: 2}

    def on_button(win, button, action, mods):
        if action == glfw.PRESS and button in buttons:
            control.press(buttons[button], *glfw.get_cursor_pos(win))
        elif action == glfw.RELEASE:
            control.release()

    def on_move(win, x, y):
        control.drag(x, y, glfw.get_window_size(win)[1])

    def on_scroll(win, dx, dy):
        control.scroll(dy, glfw.get_cursor_pos(win), glfw.get_window_size(win))

    def on_key(win, key, scancode, action, mods):
        if action != glfw.PRESS:
            return
        if key == glfw.KEY_ESCAPE:
            glfw.set_window_should_close(win, True)
        elif key == glfw.KEY_F:
            control.key("f")
        elif key == glfw.KEY_R:
            control.key("r")

    glfw.set_mouse_button_callback(window, on_button)
    glfw.set_cursor_pos_callback(window, on_move)
    glfw.set_scroll_callback(window, on_scroll)
    glfw.set_key_callback(window, on_key)
