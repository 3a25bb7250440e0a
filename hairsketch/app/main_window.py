"""The hairsketch window: menus, toolbar, sketch panel (left), GPU strand view (right), status bar.

Everything the user does becomes a session operation (``view``,
``sketch``, ``clear``, ``build``, ``edit``: Update in a new view, ``portrait``: File > Import
portrait..., aligned by hand and accepted, :mod:`~hairsketch.app.portrait_actions`, the photo
then shown under the sketch at the File menu's opacity); undo, redo,
saving and the autosave journal are the session's. Builds run on a :class:`Worker`; the UI thread
records the finished operation. Every error a user can cause is shown in a
message box and the status bar, never raised.

:class:`App` has one method per user action (``build``, ``undo``,
``open_path``, ``sketch_event`` ...), which the widgets call and tests call
directly; :meth:`App.frame` runs one UI frame and :meth:`App.run` the loop,
which draws a frame only when something changed (:mod:`~hairsketch.app.redraw`)
and reads the mouse by event between frames (:mod:`~hairsketch.app.input_queue`).
Each instance autosaves to a journal of its own (:mod:`hairsketch.session.instance`);
message boxes wait their turn, so none hides another.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import dearpygui.dearpygui as dpg
import numpy as np

from hairsketch.app import layout
from hairsketch.app.camera import OrbitCamera
from hairsketch.app.documents import DocumentActions
from hairsketch.app.edit_actions import EditActions
from hairsketch.app.edit_tools import EDIT_TOOLS
from hairsketch.app.input_queue import LEFT, MIDDLE, RIGHT, InputQueue
from hairsketch.app.portrait_actions import PortraitActions
from hairsketch.app.recent import RecentFiles
from hairsketch.app.redraw import FramePacer
from hairsketch.app.sketch_checks import build_problem, sketch_warnings
from hairsketch.app.worker import Worker, format_timings
from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.session.instance import JournalSlot, journal_dir
from hairsketch.session.session import Session

__all__ = [
    "App",
    "AppConfig",
    "NO_EDIT_SKETCH",
    "SHORTCUTS",
    "camera_for_view",
    "run_app",
    "view_from_camera",
]

NO_EDIT_SKETCH = (
    "Sketch the change in this view first: the mask starts as the hair's outline here; change it "
    "with Mask + / Mask - and draw a few strokes, then Update. Update takes the mask as the hair's "
    "outline in this view and keeps what this view does not show."
)
OUTLINE_SHOWN = "sketch view turned: the hair's outline here is the mask"
_NAMES = {"view": "view change", "sketch": "sketch", "clear": "clear", "build": "build", "edit": "update"}
_DONE = {"view": "sketch view turned", "sketch": "sketch changed", "clear": "sketch cleared"}
SHORTCUTS = """Keyboard shortcuts

Ctrl+Z  undo            Ctrl+Shift+Z or Ctrl+Y  redo
Ctrl+S  save            Ctrl+O  open            Ctrl+Q  quit
Ctrl+B  build / update

3D view (mouse over it)
F  frame the hair       R  reset the camera
left drag  orbit        right or middle drag  pan
wheel  zoom toward the cursor

Sketch panel: left drag draws with the tool chosen in the toolbar."""
_DPG_BUTTONS = (
    (dpg.mvMouseButton_Left, LEFT),
    (dpg.mvMouseButton_Right, RIGHT),
    (dpg.mvMouseButton_Middle, MIDDLE),
)
STAGES = {"R(Y)": 0.1, "S2ONet": 0.2, "O2VNet": 0.45, "V2VNet": 0.45, "growth": 0.7}
STAGES.update({"face": 0.2, "align": 0.1, "orientation": 0.3, "mask": 0.6, "sign": 0.85})  # a portrait's


def _env_path(var: str, default: str) -> Path:
    return Path(os.environ.get(var) or os.path.expanduser(default))


@dataclass(frozen=True)
class AppConfig:
    """How the window starts."""

    size: tuple = (1280, 800)
    """Viewport width, height in pixels."""
    journal_dir: Path = field(default_factory=journal_dir)
    """Where each instance keeps its autosave journal (env HAIRSKETCH_JOURNAL_DIR, else
    $XDG_CACHE_HOME/hairsketch); journals that crashed instances left are offered for recovery."""
    config_dir: Path = field(
        default_factory=lambda: _env_path("HAIRSKETCH_CONFIG_DIR", "~/.config/hairsketch")
    )
    """Where recent.json lives (env HAIRSKETCH_CONFIG_DIR)."""
    roots: int = 10000
    """Scalp roots a build grows."""
    s2o: str = "s2o"
    """S2ONet weights: a shipped name or a path (recorded in each build operation)."""
    o2v: str = "o2v"
    """O2VNet weights: a shipped name or a path."""
    v2v: str = "v2v"
    """V2VNet weights (recorded in each edit operation)."""
    samples: int | None = None
    """MSAA samples of the strand view; None: 4, or none on a software renderer (llvmpipe:
    a 4x MSAA frame of 10k strands costs seconds there)."""
    vsync: bool = True
    """Cap the frame rate at the display's (off in tests)."""
    prefetch: bool = True
    """At start, load the networks and the bust's tables on a thread (the first build starts at once)."""
    threaded_input: bool = True
    """Sample the pointer between frames on a thread of its own (X11; else once per frame)."""


def _prepare_hair(kind: str, outputs) -> None:
    """On the worker's thread: the GL upload arrays of a build's or an update's new hair
    (:func:`~hairsketch.app.strand_gl.prepare_upload`), so the frame that shows it only uploads."""
    if kind in ("build", "edit") and isinstance(outputs, dict) and "points" in outputs:
        from hairsketch.app.strand_gl import prepare_upload
        from hairsketch.core.strands import Strands

        prepare_upload(Strands(outputs["points"], outputs["offsets"]))  # the arrays the session's hair wraps


def _updates(state) -> bool:
    """Whether Build means Update (the V2VNet edit) in ``state``: there is hair, and either
    the view turned since it was made or it has been edited already (a plain build would
    throw the other views' work away; Edit > Rebuild from this view alone still can)."""
    return state.strands is not None and (state.view != state.field_view or state.edited)


def camera_for_view(view: View, camera: OrbitCamera) -> OrbitCamera:
    """``camera`` turned to look at the bust as the sketch ``view`` does (the inverse of
    :func:`view_from_camera`; roll is not an orbit camera's)."""
    from dataclasses import replace

    return replace(camera, yaw=float(-view.yaw), pitch=float(view.pitch))


def view_from_camera(camera: OrbitCamera) -> View:
    """The sketch view that shows the bust as the orbit ``camera`` sees it (no roll).

    A view rotates the bust in front of a fixed camera: the camera's eye
    direction maps to +z under ``View(-yaw, pitch)``.
    """
    return View(yaw=round(-camera.yaw, 1), pitch=round(camera.pitch, 1), roll=0.0)


class App(DocumentActions, EditActions, PortraitActions):
    """The window and its session; build it after ``dpg.create_context()`` (``run_app`` does)."""

    def __init__(self, config: AppConfig = AppConfig(), path=None):
        self.config = config
        self.bust = Bust.default()
        self.worker = Worker()
        self.recent = RecentFiles(Path(config.config_dir) / "recent.json")
        self.messages: list[tuple[str, str]] = []
        self.path: Path | None = None
        self.show_orientation = False
        self.recovery_pending = False
        self.follow_view = False
        self.pacer = FramePacer()
        self.worker_elapsed = 0.0
        """Seconds the last finished build or update took on the worker."""
        self.shown_at: tuple[float, float] | None = None
        """(perf_counter, process_time) at the end of the frame that last showed a build's hair in
        the strand view (benchmarks: "until shown")."""
        self.backdrop_at: tuple[float, float] | None = None
        """The same at the end of the frame that last drew a deferred sketch backdrop (new hair's)."""
        self._took_up = self._drew_backdrop = False
        self._started = False  # a build just started: one frame shows its button and progress bar
        self._held = None  # the journal held while a build's result is shown (Journal.hold)
        self._followed: View | None = None
        self._orphans: list = []
        self._asks: list = []
        self._saved_at: tuple | None = None
        self._pending_view: View | None = None
        self._build_from = None
        self._build_button = None
        self._laid_out = tuple(config.size)
        self.session = Session()
        self.input = InputQueue.for_display() if config.threaded_input else InputQueue(None)
        self.worker.on_result = self.input.wake  # a result is taken up at once, not at the next look
        self.worker.prepare = _prepare_hair
        self.worker.in_use = lambda: self.input.held != 0  # a drag or a stroke: a core for the window
        self._make_ui()
        self._start_gl()
        self.input.start()
        if config.prefetch:
            nets = tuple(dict.fromkeys((config.s2o, config.o2v, config.v2v)))
            self.worker.prefetch(nets, config.roots)
        try:
            self.slot: JournalSlot | None = JournalSlot(config.journal_dir)
        except OSError as e:
            self.slot = None
            self.status(f"autosave is off: {e}")
        self.start(path)

    def start(self, path=None) -> None:
        """What a start does: journal to this instance's own file (no other file is
        touched), open ``path`` when given, then offer every orphaned journal, whatever
        file was opened (a message box waits its turn behind an error about ``path``)."""
        self._start_journal(Session)
        if path is not None:
            self.open_path(path)
        self.check_autosave()
        self._refresh()

    def _do(self, kind: str, params: dict | None = None) -> bool:
        try:
            self.session.do(kind, params)
        except ValueError as e:
            self.error(str(e))
            return False
        self.status(_DONE.get(kind, kind))
        self._refresh()
        return True

    def _last_kind(self, cursor: int) -> str:
        op = self.session.operations[cursor] if 0 <= cursor < len(self.session) else None
        return _NAMES.get(op["kind"], op["kind"]) if op else "step"

    # -- user actions -------------------------------------------------------------------------
    def undo(self) -> None:
        if self.session.can_undo:
            self.session.undo()
            n = self.session.cursor
            self.status(f"undid {self._last_kind(n)} ({n} of {len(self.session)} steps applied)")
            self._refresh()
        else:
            self.status("nothing to undo")

    def redo(self) -> None:
        if self.session.can_redo:
            self.session.redo()
            n = self.session.cursor
            self.status(f"redid {self._last_kind(n - 1)} ({n} of {len(self.session)} steps applied)")
            self._refresh()
        else:
            self.status("nothing to redo")

    def clear(self) -> None:
        if self.session.state.sketch is None:
            self.status("nothing to clear in this view")
            return
        self._do("clear")

    def set_tool(self, name: str) -> None:
        """Make ``name`` the sketch panel's tool: a sketch tool (mask, stroke, eraser) or an edit tool."""
        if name in EDIT_TOOLS:
            self.set_edit_tool(name)
            return
        self.strand_panel.end_preview()
        self.sketch_panel.set_editing(False)
        layout.show_edit_tool(self, None)
        self.sketch_panel.tools.set_tool(name)
        label = next(k for k, v in layout.TOOLS.items() if v == name)
        dpg.set_value(self._tool_radio, label)
        dpg.set_value(self._hint, layout.HINTS[name])
        self.sketch_panel.redraw()

    def set_view(self, view: View) -> None:
        self._pending_view = None
        if view != self.session.state.view:
            if self._do("view", view.to_dict()) and (
                self.session.state.sketch is None or self.session.sketch_is_stale()
            ):
                if self.sketch_panel.tools.sketch.mask:  # the hair shows here: its outline is the mask
                    self.status(OUTLINE_SHOWN)
        else:
            self._refresh()

    def set_follow_view(self, on: bool) -> None:
        """Make the 3D view turn with the sketch view (and show it from there now)."""
        self.follow_view = bool(on)
        dpg.set_value(self._follow_box, self.follow_view)
        self._followed = None
        self._refresh()

    def show_shortcuts(self) -> None:
        """Help > Keyboard shortcuts."""
        self._ask(SHORTCUTS, [("OK", None)])

    def sketch_from_viewer(self) -> None:
        self.set_view(view_from_camera(self.strand_panel.control.camera))

    def set_show_orientation(self, on: bool) -> None:
        self.show_orientation = bool(on)
        dpg.set_value(self._orient_box, self.show_orientation)
        self._refresh()

    def sketch_event(self, what: str, x: float, y: float, mode: str | None = None) -> None:
        """One tool event in sketch-panel pixels (``press``, ``drag``, ``release``); ``mode``: the
        selection mode of an edit tool's press (add, subtract)."""
        self._panel_event(lambda: self.sketch_panel.event(what, x, y, mode))

    def build(self) -> None:
        """The Build / Update button: a first build, or, once there is hair and the view
        has turned (or the hair was edited), the multi-view update from this view's sketch."""
        st = self.session.state
        if self.worker.busy:
            self.status("a build is already running (Cancel stops it)")
            return
        if self.aligning is not None:
            self.error("Accept the photo's alignment first (Enter), or drop the photo (Esc)")
            return
        if _updates(st):
            self.update_hair()
            return
        self.build_single()

    def _refuse(self, problem: str | None) -> bool:
        """Show why a build cannot start (at once, no worker); True when refused."""
        if problem is not None:
            self.error(problem)
        return problem is not None

    def build_single(self) -> None:
        """Build the hair from the current view's sketch alone (the ``build`` operation)."""
        st = self.session.state
        if self.worker.busy or self._refuse(build_problem(st.sketch, st.portrait is not None)):
            return
        if not self._take_shown_sketch():
            return
        params = {"roots": int(self.config.roots), "seed": 0}
        if (self.config.s2o, self.config.o2v) != ("s2o", "o2v"):
            params.update(s2o=str(self.config.s2o), o2v=str(self.config.o2v))
        self._start("build", params, "building...")

    def _take_shown_sketch(self) -> bool:
        """Where this view's mask predates the hair the panel shows the hair's outline with the
        view's strokes instead (``Session.sketch_is_stale``): record that sketch, so a build or an
        Update takes what the user sees. False when it could not be recorded (the error is shown)."""
        shown = self.sketch_panel.tools.sketch
        if self.session.sketch_is_stale() and shown.mask:
            return self._do("sketch", {"sketch": shown.to_dict()})
        return True

    def update_hair(self) -> None:
        """Refine the current hair from this view's sketch with V2VNet (the ``edit`` operation)."""
        sketch = self.session.state.sketch
        if sketch is None or not (sketch.mask or sketch.strokes):
            self.error(NO_EDIT_SKETCH)
            return
        if not self._take_shown_sketch():
            return
        params = {"roots": int(self.config.roots), "seed": 0}
        if (self.config.s2o, self.config.v2v) != ("s2o", "v2v"):
            params.update(s2o=str(self.config.s2o), v2v=str(self.config.v2v))
        self._start("edit", params, "updating from this view...")

    def _start(self, kind: str, params: dict, text: str) -> None:
        if self.worker.busy:
            return
        self._build_from = self.session.state
        self.worker.start(kind, self.session.state, params)
        self._started = True
        dpg.configure_item(self._build_button, label="Building...")
        dpg.set_value(self._progress, 0.05)
        dpg.configure_item(self._progress, overlay="starting")
        self.status(text)

    def cancel(self) -> None:
        if self.worker.cancel():
            self.status("cancelling after the current stage...")

    # -- messages ----------------------------------------------------------------------------
    def status(self, text: str) -> None:
        self.messages.append(("info", text))
        dpg.set_value(self._status, text)
        dpg.configure_item(self._status, color=(200, 200, 200))

    def error(self, text: str) -> None:
        """Show a problem the user can fix: status bar in red and a message box."""
        self.messages.append(("error", text))
        dpg.set_value(self._status, text.splitlines()[0][:160])
        dpg.configure_item(self._status, color=(255, 110, 100))
        self._ask(text, [("OK", None)])

    @property
    def errors(self) -> list[str]:
        return [t for k, t in self.messages if k == "error"]

    def _ask(self, text: str, buttons) -> None:
        """Show a message box; while one is shown, this one waits its turn (none replaces another)."""
        if self.message_shown:
            self._asks.append((text, buttons))
            return
        dpg.set_value(self._modal_text, text)
        dpg.delete_item(self._modal_buttons, children_only=True)
        for label, action in buttons:
            dpg.add_button(
                label=label,
                width=100,
                callback=self._modal_click,
                user_data=action,
                parent=self._modal_buttons,
            )
        w, h = dpg.get_viewport_client_width() or 1280, dpg.get_viewport_client_height() or 800
        dpg.configure_item(self._modal, show=True, pos=(w // 2 - 230, h // 2 - 80))

    def _modal_click(self, sender, app_data, action) -> None:
        dpg.configure_item(self._modal, show=False)
        if action is not None:
            action()
        self._next_ask()

    def close_message(self) -> None:
        """Dismiss the message box shown (the next waiting one, if any, shows)."""
        dpg.configure_item(self._modal, show=False)
        self._next_ask()

    def _next_ask(self) -> None:
        if self._asks and not self.message_shown:
            self._ask(*self._asks.pop(0))

    @property
    def message_text(self) -> str:
        """The text of the message box shown ("" when none is)."""
        return str(dpg.get_value(self._modal_text)) if self.message_shown else ""

    @property
    def message_shown(self) -> bool:
        return bool(dpg.is_item_shown(self._modal))

    # -- per frame --------------------------------------------------------------------------------
    def frame(self) -> None:
        """One UI frame: worker events, mouse, pending view, strand view, dearpygui's frame, callbacks.

        Widget callbacks run here, on the UI thread (manual callback
        management), where the GL context is current; one that fails shows
        its error instead of ending the loop.
        """
        self._started = False
        self.tick()
        dpg.render_dearpygui_frame()
        if not self.sketch_panel.deferred:  # once new hair is shown in both panels: its shading,
            self.strand_panel.start_shading()  # and the journal's record of it (held till then)
            if self._held is not None:
                self._held.release()
                self._held = None
        if self._took_up or self._drew_backdrop:
            stamp = (time.perf_counter(), time.process_time())
            self.shown_at = stamp if self._took_up else self.shown_at
            self.backdrop_at = stamp if self._drew_backdrop else self.backdrop_at
            self._took_up = self._drew_backdrop = False
        for job in dpg.get_callback_queue() or ():
            try:
                dpg.run_callbacks([job])
            except Exception as e:
                self.error(f"internal error ({type(e).__name__}: {e})")

    def tick(self) -> None:
        size = (dpg.get_viewport_client_width(), dpg.get_viewport_client_height())
        if size != self._laid_out and min(size) > 0:
            self._laid_out = size
            layout.relayout(self)
        # a backdrop the last frame deferred (new hair, shown in the strand view first) is drawn
        # now, before a worker's result can defer another; the strand view waits a frame for it
        backdrop = self.sketch_panel.poll()
        self._drew_backdrop = backdrop
        for ev in self.worker.poll():
            self._on_worker(ev)
        if self.worker.busy:
            stage = self.worker.stage
            dpg.set_value(self._progress, STAGES.get(stage, 0.05))
            dpg.configure_item(
                self._progress, overlay=f"{stage} {time.perf_counter() - self.worker.started:.1f} s"
            )
        origin = dpg.get_viewport_pos()
        if not self.input.threaded:  # one sample per frame from dearpygui
            mx, my = dpg.get_mouse_pos(local=False)
            held = sum(bit for b, bit in _DPG_BUTTONS if dpg.is_mouse_button_down(b))
            self.input.push_frame(origin[0] + mx, origin[1] + my, held)
        samples = self.input.drain()
        if not self.message_shown and not any(dpg.is_item_shown(d) for d in self._dialogs.values()):
            self._panel_event(lambda: self.sketch_panel.poll_mouse(samples, origin))
            self.strand_panel.poll_mouse(samples, origin)
        if self._pending_view is not None and not dpg.is_mouse_button_down(dpg.mvMouseButton_Left):
            self.set_view(self._pending_view)
        drew = False if backdrop else self.strand_panel.draw()
        self._start_gl()
        if drew:
            fps = self.strand_panel.fps
            dpg.set_value(self._fps, f"strand view {fps:.1f} fps ({self.strand_panel.frame_ms:.1f} ms)")

    def _start_gl(self) -> None:
        """Start the strand view's GL renderer, and draw the sketch backdrop with it too."""
        if self.sketch_panel.gl is None and self.strand_panel._start_gl():
            from hairsketch.app.backdrop import GLBackdrop

            self.sketch_panel.use_gl(GLBackdrop(self.strand_panel.ctx, self.bust))

    def _on_worker(self, ev) -> None:
        if ev.type == "stage":
            return
        dpg.set_value(self._progress, 1.0 if ev.type == "done" else 0.0)
        dpg.configure_item(self._progress, overlay={"done": "done", "error": "failed"}.get(ev.type, ""))
        dpg.set_value(self._timings, format_timings(ev.timings))
        self._build_label(busy=False)
        if ev.type == "cancelled":
            self.status("build cancelled")
        elif ev.type == "done" and ev.kind == "locate":
            self._located(ev)
        elif ev.type == "error":
            e = ev.error
            text = str(e) if isinstance(e, ValueError) else f"internal error ({type(e).__name__}: {e})"
            what = "Import" if ev.kind in ("locate", "portrait") else "Build"
            self.error(f"{what} failed: {text}")
        elif self.session.state is not self._build_from:
            self.status("the sketch changed during the build; build again to use it")
        elif ev.op["kind"] == "portrait":
            self.session.record(ev.op)
            note = ev.op["outputs"].get("note", "")
            self.status("photo aligned" + (f" ({note})" if note else "") + ": edit the mask, then Build")
            self._refresh()
        else:
            self.worker_elapsed = ev.elapsed
            self._held = self.session._journal  # written once both panels show the hair (frame)
            if self._held is not None:
                self._held.hold()
            self.session.record(ev.op)
            n = len(self.session.state.strands)
            verb = "updated to" if ev.op["kind"] == "edit" else "built"
            carried = self.session.state.carried if ev.op["kind"] == "edit" else ()
            kinds = sorted({k for k, _, _ in carried})
            kept = f"; the {' and '.join(kinds)} since the build done again" if kinds else ""
            self.status(f"{verb} {n:,} strands in {ev.elapsed:.1f} s{kept}")
            self._refresh(defer_backdrop=True)  # the strand view first, the sketch backdrop next frame
            self._took_up = True
            self._build_label(busy=False)

    def _refresh(self, defer_backdrop: bool = False) -> None:
        """Make every view show the session's state (after any operation, undo, open ...);
        ``defer_backdrop``: new hair's sketch backdrop is drawn in the next frame
        (:meth:`SketchPanel.show`), after this one shows the hair in the strand view."""
        st = self.session.state
        a = self.aligning
        if a is not None and (a.view != st.view or self.session is not self._align_in):
            self.end_alignment()  # the photo was being placed in another view, or another session
            return
        orient = None
        if self.show_orientation and st.orientation is not None and st.field_view == st.view:
            orient = st.orientation
        self.sketch_panel.photo = self._photo(st)
        self.sketch_panel.glyphs = self._photo_glyphs(st)
        stale = st.sketch is not None and st.strands is not None and self.session.sketch_is_stale()
        self.sketch_panel.show(
            st.sketch, st.view, orient, st.strands, st.selection, defer=defer_backdrop, stale=stale
        )
        self.sketch_panel.set_warnings(self._sketch_warnings(st))
        self.strand_panel.set_strands(st.strands, st.selection)
        if self.follow_view and self._followed != st.view:
            self._followed = st.view
            self.strand_panel.set_camera(camera_for_view(st.view, self.strand_panel.control.camera))
        for tag, v in zip(self._sliders, (st.view.yaw, st.view.pitch, st.view.roll), strict=True):
            dpg.set_value(tag, v)
        self._build_label()
        name = self.path.name if self.path else "untitled"
        dirty = "*" if self.dirty else ""
        dpg.set_viewport_title(f"hairsketch - {name}{dirty}")

    def _sketch_warnings(self, st) -> list[str]:
        """:func:`sketch_warnings` of the state's sketch, recomputed only when the sketch (immutable)
        or the photo changed (else each frame would fill the mask again: 10 ms for hundreds of loops)."""
        photo = st.portrait is not None
        last = getattr(self, "_warned", None)
        if last is None or last[0] is not st.sketch or last[1] != photo:
            self._warned = (st.sketch, photo, sketch_warnings(st.sketch, photo))
        return self._warned[2]

    def _build_label(self, busy: bool | None = None) -> None:
        st = self.session.state
        update = _updates(st)
        busy = self.worker.busy if busy is None else busy
        label = "Building..." if busy else "Update" if update else "Build"
        dpg.configure_item(self._build_button, label=label)

    def screenshot(self) -> np.ndarray:
        """(H, W, 3) uint8 of the whole window as drawn now.

        dearpygui writes its frame buffer to a PNG file (its Python-callback
        variant calls back without the GIL while other threads run).
        """
        import tempfile

        from hairsketch.core.images import load_rgb

        for _ in range(2):  # a texture set in a frame shows from the next one on
            self.frame()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "frame.png"
            dpg.output_frame_buffer(file=str(path))
            for _ in range(20):
                self.frame()
                if path.exists() and path.stat().st_size > 0:
                    break
            time.sleep(0.05)
            return load_rgb(path)

    def shutdown(self) -> None:
        """Exit: stop the worker and close the journal; remove it unless work is unsaved.

        Closing the window on unsaved changes keeps the journal, so the next
        start offers to recover them.
        """
        self.worker.cancel()
        self.worker.wait(5.0)
        self.input.stop()
        self.close_session()
        self.strand_panel.release()

    # -- the loop ------------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        """A build, the hair's shading or a backdrop is being computed."""
        return self.worker.busy or self.strand_panel.shading or self.sketch_panel.rendering

    @property
    def changed(self) -> bool:
        """Something waits to be shown: a worker's result (its stage events wait for the next
        progress frame), a build just started, a view to commit, a panel to redraw."""
        return (
            self.worker.has_result
            or self._started
            or self._pending_view is not None
            or self.strand_panel.needs_draw
            or self.sketch_panel.needs_poll
        )

    def run(self, max_frames: int | None = None, max_seconds: float | None = None, pacer=None) -> int:
        """The main loop: a frame only when something changed (:mod:`~hairsketch.app.redraw`),
        sleeping until input arrives otherwise; returns the frames drawn.

        Without a sampling thread (no X) every iteration draws, as input is
        only read by frames.
        """
        pacer = pacer or self.pacer
        self.pacer = pacer
        first = pacer.frames
        end = None if max_seconds is None else time.perf_counter() + max_seconds
        while dpg.is_dearpygui_running() and (max_frames is None or pacer.frames - first < max_frames):
            now = time.perf_counter()
            if end is not None and now >= end:
                break
            busy = self.busy
            if not self.input.threaded or pacer.due(now, self.input.take_activity(), self.changed, busy):
                self.frame()
                pacer.drew(now)
            else:
                pacer.skipped += 1
                self.input.wait_activity(pacer.wait_s(now, busy))
        return pacer.frames - first

    # -- widgets (built in layout.py) -------------------------------------------------------
    def _make_ui(self) -> None:
        layout.make_ui(self)

    def _fill_recent(self) -> None:
        layout.fill_recent(self)


def run_app(path=None, config: AppConfig = AppConfig(), max_frames: int | None = None) -> int:
    """Open the window (on ``path``, a .hairsession, when given) and run until it closes.

    returns : the number of frames drawn. Raises RuntimeError when no window
    can be opened (no display).
    """
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise RuntimeError("cannot open a window: no display (run on a desktop, or under xvfb-run)")
    dpg.create_context()
    try:
        app = App(config, path)
        frames = app.run(max_frames)
        app.shutdown()
        return frames
    finally:
        dpg.destroy_context()
