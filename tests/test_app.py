"""The desktop app, driven in-process under Xvfb (skipped visibly when no display can be made).

The sketch tools get synthetic events through ``App.sketch_event`` (panel
pixels), actions are called as the widgets call them, and the window is
checked on ``dpg.output_frame_buffer`` screenshots. Builds use a fast fake
``build`` compute (strands standing in front of the mask) except where the
shipped weights are needed.
"""

import os
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hairsketch.app.worker import Worker
from hairsketch.core.frame import FULL, View
from hairsketch.core.sketch import fill_polygons
from hairsketch.core.strands import Strands
from hairsketch.session import operations
from hairsketch.session.operations import OpKind, strands_outputs
from hairsketch.session.session import Session

WEIGHTS = Path(operations.__file__).resolve().parents[1] / "models" / "weights"
HAIR_Z = 0.2  # the fake hair stands in front of the face


def _fake_compute(state, params, progress=None, gate: threading.Event | None = None):
    """A valid build output: one short strand per 4th mask pixel (128 px), in front of the bust."""
    say = progress or (lambda stage: None)
    say("S2ONet")
    if gate is not None:
        gate.wait(10)
    say("O2VNet")
    sketch = state.sketch
    if sketch is None:
        raise operations.OperationError("build: there is no sketch in this view")
    _, mask = sketch.rasterize(128)
    if not mask.any():
        from hairsketch.pipeline import BuildError

        raise BuildError("the sketch has no hair mask: draw the hair contour first")
    say("growth")
    rows, cols = np.nonzero(mask)
    keep = slice(None, None, 4)
    xy = FULL.pixel_to_world_xy(np.stack([cols[keep] + 0.5, rows[keep] + 0.5], 1), 128)
    n = len(xy)
    pts = np.zeros((n, 3, 3), np.float32)
    pts[:, :, :2] = xy[:, None, :]
    pts[:, :, 1] -= np.array([0.0, 0.004, 0.008])
    pts[:, :, 2] = HAIR_Z
    orientation = np.zeros((2, 128, 128), np.float32)
    orientation[1][mask] = -1.0
    return {
        "orientation": orientation,
        "field": np.zeros((3, 4, 4, 4), np.float32),
        "field_view": state.view.to_dict(),
        **strands_outputs(Strands.from_array(pts)),
        "timings": {},
    }


@pytest.fixture
def fake_build(monkeypatch):
    gate = {"event": None}

    def compute(state, params, progress=None):
        return _fake_compute(state, params, progress, gate["event"])

    for kind in ("build", "edit"):
        monkeypatch.setitem(operations.KINDS, kind, OpKind(kind, operations.KINDS[kind].apply, compute, True))
    return gate


# -- the worker, no window ------------------------------------------------------------------------


def _wait_events(worker, kind, timeout=60.0):  # the first start imports torch (10 s and more under load)
    events, t = [], time.perf_counter()
    while time.perf_counter() - t < timeout:
        events += worker.poll()
        if any(e.type == kind for e in events):
            return events
        time.sleep(0.01)
    raise AssertionError(f"no {kind} event; got {[e.type for e in events]}")


def _sketched_state():
    s = Session()
    mask = (np.array([[30.0, 20], [100, 20], [100, 90], [30, 90]]),)
    from hairsketch.core.sketch import Sketch

    s.do("sketch", {"sketch": Sketch((128, 128), View(), mask).to_dict()})
    return s


def test_worker_computes_off_thread_and_reports_stages(fake_build):
    s = _sketched_state()
    w = Worker()
    w.start("build", s.state, {"roots": 10})
    events = _wait_events(w, "done")
    assert [e.stage for e in events if e.type == "stage"] == ["S2ONet", "O2VNet", "growth"]
    done = events[-1]
    assert list(done.timings) == ["prepare", "S2ONet", "O2VNet", "growth"] and done.op["kind"] == "build"
    s.record(done.op)  # the UI thread records it
    assert len(s.state.strands) > 10 and not w.busy


def test_worker_cancels_between_stages_and_reports_errors(fake_build):
    s = _sketched_state()
    w = Worker()
    fake_build["event"] = gate = threading.Event()
    w.start("build", s.state)
    with pytest.raises(RuntimeError, match="still running"):
        w.start("build", s.state)
    assert w.cancel()
    gate.set()
    assert _wait_events(w, "cancelled")[-1].type == "cancelled"
    assert not w.cancel()  # idle
    w.start("build", Session().state)  # no sketch: an OperationError comes back, not raised
    err = _wait_events(w, "error")[-1]
    assert isinstance(err.error, ValueError) and "no sketch" in str(err.error)


def test_stage_events_are_not_a_result_the_window_must_draw_at_once(fake_build):
    s = _sketched_state()
    w = Worker()
    fake_build["event"] = gate = threading.Event()
    w.start("build", s.state, {"roots": 10})
    t = time.perf_counter()
    while not w.has_events and time.perf_counter() - t < 10:
        time.sleep(0.01)
    assert w.has_events and not w.has_result  # "S2ONet" only: it waits for the next progress frame
    gate.set()
    w.wait(10)
    assert w.has_result
    events = w.poll()
    assert [e.type for e in events][-1] == "done" and not w.has_result and not w.has_events


# -- the window ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def display():
    """An Xvfb display of our own (or the current one when Xvfb is missing)."""
    pytest.importorskip("dearpygui", reason="dearpygui not installed: pip install dearpygui")
    from hairsketch.app.xvfb import start_xvfb

    if shutil.which("Xvfb") is None:
        if os.environ.get("DISPLAY"):
            yield os.environ["DISPLAY"]
            return
        pytest.skip("no display and no Xvfb: apt-get install xvfb")
    started = start_xvfb()
    if started is None:
        pytest.skip("Xvfb did not start")
    proc, name = started
    old = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = name
    yield name
    if old is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = old
    proc.terminate()
    proc.wait(5)


@pytest.fixture(scope="module")
def _window(display, tmp_path_factory):
    """One window per test process (dearpygui does not survive a second context in one process)."""
    import dearpygui.dearpygui as dpg

    from hairsketch.app.main_window import App, AppConfig

    tmp = tmp_path_factory.mktemp("app")
    dpg.create_context()
    config = AppConfig(
        journal_dir=tmp / "journals", config_dir=tmp / "config", vsync=False, samples=0, prefetch=False
    )
    app = App(config)
    yield app
    app.shutdown()
    dpg.destroy_context()


@pytest.fixture
def app(_window, tmp_path):
    """The window, reset to a new session journaled in this test's folder."""
    from dataclasses import replace

    from hairsketch.app.camera import OrbitCamera
    from hairsketch.session.instance import JournalSlot

    a = _window
    a.worker.cancel()
    a.worker.wait(30)
    a.worker.poll()
    a._asks.clear()
    a.close_message()
    a.close_session()  # gives up the last test's journal slot
    a.config = replace(a.config, journal_dir=tmp_path / "journals")
    a.slot = JournalSlot(a.config.journal_dir)
    a._orphans, a.recovery_pending = [], False
    a.new()
    a.messages.clear()
    a.set_tool("mask_add")
    a.set_show_orientation(False)
    a.set_follow_view(False)
    a.strand_panel.set_camera(OrbitCamera())
    for _ in range(3):
        a.frame()
    return a


def _lasso(app, points):
    app.sketch_event("press", *points[0])
    for p in points[1:]:
        app.sketch_event("drag", *p)
    app.sketch_event("release", *points[0])


def _stroke(app, points):
    app.sketch_event("press", *points[0])
    for p in points[1:-1]:
        app.sketch_event("drag", *p)
    app.sketch_event("release", *points[-1])


def _until_built(app, timeout=60.0):
    t = time.perf_counter()
    while app.worker.busy and time.perf_counter() - t < timeout:
        app.frame()
    for _ in range(3):
        app.frame()
    app.strand_panel.wait_shading()
    for _ in range(3):
        app.frame()


LASSO = [(180, 90), (330, 90), (360, 200), (300, 300), (200, 300), (150, 200)]


def _strand_region(app, img):
    import dearpygui.dearpygui as dpg

    x0, y0 = (int(v) for v in dpg.get_item_rect_min(app.strand_panel.image))
    w, h = app.strand_panel.size
    return img[y0 : y0 + h, x0 : x0 + w].astype(np.int16)


def _sketch_region(app, img):
    import dearpygui.dearpygui as dpg

    x0, y0 = (int(v) for v in dpg.get_item_rect_min(app.sketch_panel.drawlist))
    n = app.sketch_panel.size
    return img[y0 : y0 + n, x0 : x0 + n].astype(np.int16)


def _projected_mask(app):
    """(h, w) bool: the lasso seen by the strand camera, at the fake hair's depth, dilated 3 px."""
    from scipy.ndimage import binary_dilation

    k = 128 / app.sketch_panel.size  # panel px -> 128 px sketch space
    xy = FULL.pixel_to_world_xy(np.array(LASSO, np.float64) * k, 128)
    world = np.column_stack([xy, np.full(len(xy), HAIR_Z)])
    px = app.strand_panel.control.camera.project(world, app.strand_panel.size)[:, :2]
    w, h = app.strand_panel.size
    return binary_dilation(fill_polygons([px], (h, w)), iterations=3)


def test_sketch_build_undo_redo_save_open(app, fake_build, tmp_path):
    from hairsketch.app.camera import OrbitCamera

    app.strand_panel.set_camera(OrbitCamera(fov=0.0, target=(0.0, 1.6, 0.0), ortho_height=0.6))
    app.set_tool("mask_add")
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    st = app.session.state
    assert len(app.session) == 2 and len(st.sketch.mask) == 1 and len(st.sketch.strokes) == 1
    before = _strand_region(app, app.screenshot())

    t = time.perf_counter()
    app.build()
    assert time.perf_counter() - t < 0.5  # returned at once: the UI goes on
    _until_built(app)
    assert app.session.state.strands is not None and not app.errors, app.messages
    after = _strand_region(app, app.screenshot())
    hair = np.abs(after - before).max(axis=2) > 30
    inside = _projected_mask(app)
    assert hair.sum() > 500, "no hair in the strand view"
    assert (hair & inside).sum() / hair.sum() > 0.97, "hair outside the mask's projection"
    (hy, hx), (my, mx) = np.nonzero(hair), np.nonzero(inside)
    assert np.ptp(hx) > 0.8 * np.ptp(mx) and np.ptp(hy) > 0.8 * np.ptp(my), "hair fills the mask"

    app.set_show_orientation(True)  # the build's orientation map under the sketch
    app.sketch_panel.wait_backdrop()
    shown = _sketch_region(app, app.screenshot())
    app.set_show_orientation(False)
    app.sketch_panel.wait_backdrop()
    hidden = _sketch_region(app, app.screenshot())
    changed = np.abs(shown - hidden).max(axis=2) > 40
    assert changed[200, 250] and not changed[20, 20] and changed.sum() > 10000

    app.undo()
    for _ in range(3):
        app.frame()
    undone = _strand_region(app, app.screenshot())
    assert app.session.state.strands is None
    assert (np.abs(undone - before).max(axis=2) > 30).sum() < 20, "hair still shown after undo"
    app.redo()
    for _ in range(3):
        app.frame()
    assert (np.abs(_strand_region(app, app.screenshot()) - after).max(axis=2) > 30).sum() < 50

    path = tmp_path / "two.hairsession"
    assert app.save_path(path) and path.exists()
    saved = app.session.state
    app.new()
    assert app.session.state.strands is None
    assert app.open_path(path)
    st = app.session.state
    assert len(app.session) == 3 and st.strands.equals(saved.strands) and st.sketch.equals(saved.sketch)
    assert str(path.resolve()) in app.recent.path.read_text()
    obj = tmp_path / "hair.obj"
    assert app.export_path(obj) and obj.stat().st_size > 100
    assert not app.errors


def test_user_errors_are_shown_not_raised(app, tmp_path):
    from hairsketch.app.sketch_checks import NO_MASK, NO_STROKES

    app.build()  # nothing drawn: refused at once, no worker
    assert not app.worker.busy and app.message_shown and app.errors[-1] == NO_MASK
    app.close_message()
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    app.build()  # strokes but no mask
    assert not app.worker.busy and app.errors[-1] == NO_MASK and "build: build" not in app.errors[-1]
    app.close_message()
    app.clear()
    app.set_tool("mask_add")
    _lasso(app, LASSO)
    app.build()  # a mask but no strokes
    assert not app.worker.busy and app.errors[-1] == NO_STROKES
    app.close_message()
    bad = tmp_path / "damaged.hairsession"
    bad.write_bytes(b"HAIRSESS" + os.urandom(200))
    n = len(app.session)
    assert not app.open_path(bad)
    assert "damaged.hairsession" in app.errors[-1] and len(app.session) == n
    assert not app.export_path(tmp_path / "x.obj") and "build the hair first" in app.errors[-1]
    app.frame()


def test_cancel_and_update_in_another_view(app, fake_build):
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    fake_build["event"] = gate = threading.Event()
    app.build()
    app.cancel()
    gate.set()
    _until_built(app)
    assert app.session.state.strands is None and "cancelled" in app.messages[-1][1]
    fake_build["event"] = None
    app.build()
    _until_built(app)
    assert app.session.state.strands is not None
    app.set_view(View(90.0))
    assert app.session.state.view == View(90.0) and app.session.state.sketch is None
    app.set_view(View(0.0, 30.0, 0.0))  # from above the (fake, flat) hair shows: its outline is the mask
    assert app.sketch_panel.tools.sketch.mask and "hair's outline" in app.messages[-1][1]
    app.set_view(View(90.0))
    app.set_tool("mask_add")
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    old = app.session.state.strands
    app.build()  # "Update": the multi-view edit
    _until_built(app)
    last = app.session.operations[app.session.cursor - 1]
    assert last["kind"] == "edit" and app.session.state.strands is not old
    assert app.session.state.field_view == View(90.0) and "updated to" in app.messages[-1][1]
    import dearpygui.dearpygui as dpg

    # the hair went through an edit: in this same view, Build still means Update
    assert dpg.get_item_configuration(app._build_button)["label"] == "Update"
    app.set_view(View())  # the front's mask predates the side's Update: the hair's outline is shown
    assert app.session.sketch_is_stale() and app.sketch_panel.tools.sketch.mask
    assert "hair's outline" in app.messages[-1][1]
    shown, n = app.sketch_panel.tools.sketch, len(app.session.operations)
    app.build()  # Update: the outline shown, with the front's strokes, is recorded first
    _until_built(app)
    assert [op["kind"] for op in app.session.operations[n:]] == ["sketch", "edit"]
    assert app.session.operations[n]["params"]["sketch"] == shown.to_dict()
    app.set_view(View(90.0))
    app.set_view(View(-90.0))
    app.build()  # a new view with no sketch yet: told what to do, nothing runs
    assert "Sketch the change" in app.errors[-1] and not app.worker.busy
    app.close_message()
    old = app.session.state.strands
    app.set_view(View(90.0))  # its mask predates the front's Update: the outline shown is built from
    n = len(app.session.operations)
    app.build_single()  # Edit menu: "Rebuild from this view alone"
    _until_built(app)
    assert [op["kind"] for op in app.session.operations[n:]] == ["sketch", "build"]
    assert app.session.state.strands is not old


def _dead_pid() -> int:
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _crash_journal(folder, views=(30.0, 60.0), file=None) -> Path:
    """A journal as a killed instance leaves it: its lock names a dead pid (and ``file``)."""
    import json

    folder.mkdir(parents=True, exist_ok=True)
    pid = _dead_pid()
    journal = folder / f"autosave-{pid}-dead.journal"
    s = Session(journal=journal)
    for yaw in views:
        s.do("view", View(yaw).to_dict())
    s._journal._file.close()  # the process "dies": no clean close
    lock = {"pid": pid, "file": None if file is None else str(file)}
    journal.with_suffix(".lock").write_text(json.dumps(lock))
    return journal


def test_crash_journal_is_offered_for_recovery(app, tmp_path):
    journal = _crash_journal(app.slot.folder)
    app.check_autosave()  # what a start does
    assert app.recovery_pending and app.message_shown and "Recover" in _modal_text(app)
    _click(app, "Recover")
    assert len(app.session) == 2 and app.session.state.view == View(60.0)
    assert not journal.exists() and journal.with_name(journal.name + ".bak").exists()
    assert not app.recovery_pending and not app.message_shown
    app.undo()
    assert app.session.state.view == View(30.0) and app.dirty
    app.guarded(app.new)  # unsaved work: asks first
    assert app.message_shown and "unsaved" in _modal_text(app) and len(app.session) == 2
    app.close_message()
    assert app.save_path(tmp_path / "saved") and not app.dirty
    own = app.slot.journal
    app.close_session()  # what a clean exit does
    assert not own.exists()  # nothing to recover next time


def _click(app, label):
    """Press the message box's button ``label`` as the user would."""
    import dearpygui.dearpygui as dpg

    assert app.message_shown, "no message box is shown"
    for b in dpg.get_item_children(app._modal_buttons, 1):
        if dpg.get_item_label(b) == label:
            app._modal_click(b, None, dpg.get_item_user_data(b))
            return
    raise AssertionError(f"no button {label!r} in the message box: {_modal_text(app)!r}")


def _modal_text(app):
    import dearpygui.dearpygui as dpg

    return dpg.get_value(app._modal_text)


def test_sketch_from_viewer_angle_faces_the_camera():
    pytest.importorskip("dearpygui", reason="dearpygui not installed")
    from hairsketch.app.camera import OrbitCamera
    from hairsketch.app.main_window import view_from_camera

    cam = OrbitCamera().orbit(-70, 25)
    view = view_from_camera(cam)
    eye_dir = -cam.forward
    assert np.allclose(view.apply_dirs(eye_dir), [0, 0, 1], atol=0.01)


@pytest.mark.skipif(not (WEIGHTS / "s2o_v2.pt").exists(), reason="shipped weights not trained yet")
def test_real_build(app):
    from dataclasses import replace

    _lasso(app, [(150, 60), (360, 60), (400, 250), (330, 330), (180, 330), (120, 250)])
    app.set_tool("stroke")
    _stroke(app, [(250, 70), (240, 150), (230, 250), (225, 300)])
    app.config = replace(app.config, roots=1000)
    app.build()
    _until_built(app, timeout=120)
    assert not app.errors, app.errors
    strands = app.session.state.strands
    assert strands is not None and len(strands) > 100 and app.session.state.orientation.shape == (2, 128, 128)
    assert "built" in app.messages[-1][1]
    # Update from the side: the multi-view V2VNet edit of that hair
    app.set_view(View(90.0))
    app.set_tool("mask_add")
    _lasso(app, [(180, 60), (330, 60), (360, 250), (330, 380), (200, 380), (160, 250)])
    app.set_tool("stroke")
    _stroke(app, [(300, 120), (310, 250), (315, 370)])
    app.build()
    _until_built(app, timeout=120)
    assert not app.errors, app.errors
    last = app.session.operations[app.session.cursor - 1]
    assert last["kind"] == "edit" and last["outputs"]["rotated"].shape == last["outputs"]["field"].shape
    assert app.session.state.strands is not strands and app.session.state.field_view == View(90.0)
    assert "updated to" in app.messages[-1][1]


class _FakeMouse:
    """Real pointer events on the X display through the XTest extension (ctypes, no extra package)."""

    def __init__(self, display):
        import ctypes

        try:
            self.x11 = ctypes.CDLL("libX11.so.6")
            self.xtst = ctypes.CDLL("libXtst.so.6")
        except OSError as e:
            pytest.skip(f"no XTest library: {e}")
        self.x11.XOpenDisplay.restype = ctypes.c_void_p
        self.dpy = ctypes.c_void_p(self.x11.XOpenDisplay(display.encode()))
        if not self.dpy:
            pytest.skip(f"cannot open display {display}")

    def move(self, x, y):
        self.xtst.XTestFakeMotionEvent(self.dpy, -1, int(x), int(y), 0)
        self.x11.XFlush(self.dpy)

    def key(self, name: str, down: bool):
        code = self.x11.XKeysymToKeycode(self.dpy, self.x11.XStringToKeysym(name.encode()))
        self.xtst.XTestFakeKeyEvent(self.dpy, code, bool(down), 0)
        self.x11.XFlush(self.dpy)

    def button(self, down: bool, button: int = 1):
        self.xtst.XTestFakeButtonEvent(self.dpy, button, bool(down), 0)
        self.x11.XFlush(self.dpy)


def test_real_mouse_draws_a_stroke_and_orbits_the_view(app, display):
    import dearpygui.dearpygui as dpg

    mouse = _FakeMouse(display)

    def settle(n=3):
        for _ in range(n):
            time.sleep(0.01)
            app.frame()

    vx, vy = dpg.get_viewport_pos()
    ox, oy = dpg.get_item_rect_min(app.sketch_panel.drawlist)
    k = 512 / app.sketch_panel.size
    app.set_tool("stroke")
    path = [(200, 100 + 20 * i) for i in range(10)]
    mouse.move(vx + ox + path[0][0], vy + oy + path[0][1])
    settle()
    mouse.button(True)
    settle()
    for x, y in path[1:]:
        mouse.move(vx + ox + x, vy + oy + y)
        settle(1)
    mouse.button(False)
    settle()
    sketch = app.session.state.sketch
    assert sketch is not None and len(sketch.strokes) == 1, app.messages
    s = sketch.strokes[0] / k  # back to panel pixels
    assert np.allclose(s[0], path[0], atol=3) and np.allclose(s[-1], path[-1], atol=3)

    sx, sy = dpg.get_item_rect_min(app.strand_panel.image)
    yaw0 = app.strand_panel.control.camera.yaw
    mouse.move(vx + sx + 200, vy + sy + 200)
    settle()
    mouse.button(True)
    settle()
    for i in range(1, 6):
        mouse.move(vx + sx + 200 + 20 * i, vy + sy + 200)
        settle(1)
    mouse.button(False)
    settle()
    assert app.strand_panel.control.camera.yaw == pytest.approx(yaw0 - 100 * 0.4, abs=5)
    assert len(app.session) == 1  # orbiting the 3D view records nothing

    def chord(*keys):
        for k in keys:
            mouse.key(k, True)
            settle(1)
        for k in reversed(keys):
            mouse.key(k, False)
        settle(2)

    chord("Control_L", "z")
    assert app.session.cursor == 0 and app.session.state.sketch is None
    chord("Control_L", "Shift_L", "z")
    assert app.session.cursor == 1
    chord("Control_L", "z")
    chord("Control_L", "y")
    assert app.session.cursor == 1 and len(app.session.state.sketch.strokes) == 1


def test_view_sliders_eraser_and_clear_are_operations(app):
    import dearpygui.dearpygui as dpg

    from hairsketch.app import layout

    for tag, v in zip(app._sliders, (45.0, 10.0, 0.0), strict=True):
        dpg.set_value(tag, v)
    layout._slid(app)  # what moving a slider calls: a quick preview, no operation yet
    assert len(app.session) == 0
    app.frame()  # the mouse is up: the view is committed
    assert app.session.state.view == View(45.0, 10.0, 0.0) and len(app.session) == 1
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    app.set_tool("eraser")
    _stroke(app, [(246, 170), (244, 190)])
    assert len(app.session.state.sketch.strokes) == 0 and len(app.session.state.sketch.mask) == 1
    app.clear()
    assert app.session.state.sketch is None and len(app.session) == 5
    app.undo()
    assert len(app.session.state.sketch.mask) == 1
    assert dpg.get_viewport_title().endswith("*")  # unsaved


def test_a_damaged_journal_is_refused_and_kept(app, tmp_path):
    journal = app.slot.folder / "autosave.journal"  # the one fixed journal of earlier versions: no lock
    journal.write_bytes(b"not a journal at all")
    app.check_autosave()
    assert app.recovery_pending
    app.recover_autosave()
    assert "could not be recovered" in app.errors[-1] and "autosave.journal" in app.errors[-1]
    bak = app.slot.folder / "autosave.journal.bak"
    assert len(app.session) == 0 and bak.read_bytes() == b"not a journal at all"


def test_app_command_refuses_bad_arguments_in_one_line(capsys, monkeypatch):
    from hairsketch.cli import main

    assert main(["app", "--roots", "0"]) == 2
    assert "--roots must be at least 1" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if pytest.importorskip("dearpygui", reason="dearpygui not installed"):
        assert main(["app"]) == 2
        assert "no display" in capsys.readouterr().err


# -- the edit tools in the window (their state machines: test_app_tools.py) -------------------------


def _tool_drag(app, points, mode=None):
    app.sketch_event("press", *points[0], mode)
    for p in points[1:-1]:
        app.sketch_event("drag", *p)
    app.sketch_event("release", *points[-1])


def _orange(img) -> np.ndarray:
    """(h, w) bool: the selection's highlight colour (orange) in an (h, w, 3) screenshot region."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r - b > 90) & (r > 150) & (g > 60)


def test_edit_tools_cut_select_deform_in_the_window(app, display):
    import dearpygui.dearpygui as dpg
    from test_app_tools import PANEL, SAMPLE, _cut_line, _handle, _scalp_spot

    from hairsketch.app import layout
    from hairsketch.tools.select import paint_mask, select_on_scalp

    assert app.open_path(SAMPLE)
    k = app.sketch_panel.size / PANEL  # the helpers' panel pixels -> this window's
    scaled = lambda pts: [(x * k, y * k) for x, y in pts]  # noqa: E731
    n0 = len(app.session)

    # every tool has a button with its key in the label and a tooltip; the key selects it
    mouse = _FakeMouse(display)
    for tool, (label, key, _) in layout.EDIT_TOOLS.items():
        assert dpg.get_item_label(app._edit_buttons[tool]) == f"{label} ({key})"
        mouse.key(key.lower(), True)
        mouse.key(key.lower(), False)
        for _ in range(3):
            app.frame()
        assert app.edit_tool == tool and layout.EDIT_HINTS[tool] in app.messages[-1][1]
    assert len({key for _, key, _ in layout.EDIT_TOOLS.values()}) == len(layout.EDIT_TOOLS)

    # cut: a stroke that crosses nothing says so and changes nothing; one across the hair cuts
    app.set_tool("cut")
    _tool_drag(app, scaled([(2, 2), (20, 2), (40, 3)]))
    assert app.message_shown and "crosses no strand" in app.errors[-1] and len(app.session) == n0
    app.close_message()
    before = app.session.state.strands
    _tool_drag(app, scaled(_cut_line(app.session.state)))
    assert app.session.operations[-1]["kind"] == "cut" and not app.message_shown, app.errors
    cut = app.session.state.strands
    assert cut.n_points < before.n_points and "cut:" in app.messages[-1][1]

    # select on the scalp: the session's selection is the brush's, and the strand view shows it
    plain = _strand_region(app, app.screenshot())
    app.set_tool("select")
    app.set_brush(24.0)
    spot = np.array(_scalp_spot(app.session.state))
    _tool_drag(app, scaled([spot, spot]))
    st = app.session.state
    want = select_on_scalp(cut, paint_mask([(spot * 2)[None]], 24.0, (512, 512)), st.view)
    assert st.selection is not None and np.array_equal(st.selection, want) and want.any()
    lit = _strand_region(app, app.screenshot())
    assert _orange(lit).sum() > _orange(plain).sum() + 200, "the selection is not highlighted"

    # deform: nothing selected says so; the drag previews without recording; the release records it
    app.select_all("clear")
    app.set_tool("deform")
    n = len(app.session)
    app.sketch_event("press", *(np.array(_handle(st, want)) * k))
    assert "nothing is selected" in app.errors[-1] and len(app.session) == n
    app.close_message()
    app.undo()  # the selection is back
    h = np.array(_handle(app.session.state, want)) * k
    app.set_radius(60.0)
    app.sketch_event("press", *h)
    for t in np.linspace(0.25, 1.0, 4):
        app.sketch_event("drag", *(h + t * np.array([-25.0, -10.0]) * k))
        app.frame()
    assert app.strand_panel.previewing and len(app.session) == n
    preview = app.sketch_panel.edit.preview_strands
    moving = _strand_region(app, app.screenshot())
    assert (np.abs(moving - lit).max(axis=2) > 40).sum() > 100, "the strand view does not show the drag"
    app.sketch_event("release", *(h + np.array([-25.0, -10.0]) * k))
    assert app.session.operations[app.session.cursor - 1]["kind"] == "deform", app.errors
    done = app.session.state.strands
    assert not app.strand_panel.previewing and np.allclose(done.points, preview.points, atol=1e-6)
    assert "deform: moved" in app.messages[-1][1]
    app.undo()
    assert app.session.state.strands.equals(cut)


def test_curl_in_the_window_records_an_undoable_operation(app):
    import dearpygui.dearpygui as dpg
    from test_app_tools import SAMPLE

    assert app.open_path(SAMPLE)
    before = app.session.state.strands
    app.set_tool("curl")
    app.set_edit_option("curl_radius", 5.0)
    app.set_edit_option("curl_period", 20.0)
    assert dpg.get_value(app._edit_widgets["curl_radius"]) == pytest.approx(5.0)
    assert app.apply_edit(), app.errors
    op = app.session.operations[app.session.cursor - 1]
    assert op["kind"] == "curl" and op["params"] == {"radius": 0.005, "period": 0.02, "roundness": 1.0}
    curled = app.session.state.strands
    assert len(curled) == len(before) and curled.n_points > 2 * before.n_points
    assert app.strand_panel.strands is curled and "curl: all" in app.messages[-1][1]
    app.set_edit_option("curl_radius", 500.0)  # the field clamps; set directly past it: a clear error
    assert not app.apply_edit() and "radius must be" in app.errors[-1]
    app.close_message()
    app.undo()
    assert app.session.state.strands.equals(before)


# -- no lost work: per-instance journals ------------------------------------------------------------


def _own_ops(app):
    from hairsketch.session.journal import recover_journal

    app.session.flush_journal()  # the app's journal writes behind, on a thread
    return recover_journal(app.slot.journal)["operations"]


def test_starting_with_a_file_after_a_crash_offers_the_crash_work(app, tmp_path):
    mine = tmp_path / "mine.hairsession"
    saved = Session()
    saved.do("view", View(-45.0).to_dict())
    saved.save(mine)
    journal = _crash_journal(app.slot.folder, file=mine)
    before = journal.read_bytes()
    app.start(mine)  # `hairsketch app mine.hairsession` after the crash
    assert app.session.state.view == View(-45.0) and app.path == mine
    assert journal.read_bytes() == before, "the crash journal was touched before recovery was offered"
    assert app.message_shown and "mine.hairsession" in _modal_text(app)
    _click(app, "Recover")
    assert [op["params"]["yaw"] for op in app.session.operations] == [30.0, 60.0]
    assert app.path == mine.resolve() and app.dirty  # the recovered work remembers its file
    assert len(_own_ops(app)) == 2  # and is journaled again, in this instance's own file
    assert journal.with_name(journal.name + ".bak").read_bytes() == before


def test_two_crash_journals_are_both_offered_and_later_keeps_them(app):
    first = _crash_journal(app.slot.folder, views=(10.0,))
    second = _crash_journal(app.slot.folder, views=(20.0,))
    app.check_autosave()
    assert "1 more" in _modal_text(app)
    _click(app, "Discard")
    assert not first.exists() and first.with_name(first.name + ".bak").exists()  # kept as a backup
    assert app.message_shown and app.recovery_pending  # the second one is offered next
    _click(app, "Later")
    assert second.exists() and not app.message_shown and not app.recovery_pending
    app.check_autosave()  # the next start offers it again
    assert app.recovery_pending


def test_a_live_instance_is_not_offered_and_a_killed_one_is(app, tmp_path):
    import signal

    from test_instance import spawn_instance

    p, journal = spawn_instance(app.slot.folder, tmp_path / "theirs.hairsession")
    try:
        app.check_autosave()
        assert not app.recovery_pending and not app.message_shown  # running next to us
        app.sketch_event("press", 10, 10)  # both instances journal at once
        app.set_view(View(15.0))
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        p.kill()
    assert len(recover_journal_ops(journal)) == 2 and len(_own_ops(app)) == 1
    app.check_autosave()
    assert app.recovery_pending and "theirs.hairsession" in _modal_text(app)
    _click(app, "Recover")  # this session is unsaved: asked first
    assert "unsaved" in _modal_text(app)
    _click(app, "Discard")
    assert [op["params"]["yaw"] for op in app.session.operations] == [20.0, 40.0]


def recover_journal_ops(path):
    from hairsketch.session.journal import recover_journal

    return recover_journal(path)["operations"]


def test_a_damaged_file_shows_the_whole_message_and_autosave_goes_on(app, tmp_path):
    bad = tmp_path / "damaged.hairsession"
    bad.write_bytes(b"HAIRSESS" + os.urandom(200))
    journal = _crash_journal(app.slot.folder)
    app.start(bad)  # from the command line, with a crash journal left too
    text = app.errors[-1]
    assert text.startswith("Cannot open damaged.hairsession: ") and len(text) > 40
    assert _modal_text(app) == text  # the whole message, in the box
    app.close_message()
    assert app.message_shown and "Recover" in _modal_text(app)  # the prompt waited its turn
    _click(app, "Discard")
    assert journal.with_name(journal.name + ".bak").exists()
    app.set_view(View(30.0))
    assert len(_own_ops(app)) == 1  # autosave works
    assert not app.open_path(bad)  # File > Open
    assert _modal_text(app) == app.errors[-1] and "damaged.hairsession" in app.errors[-1]
    app.close_message()
    app.set_view(View(50.0))
    assert len(_own_ops(app)) == 2


# -- the small things -------------------------------------------------------------------------------


def _built(app):
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    app.build()
    _until_built(app)
    assert app.session.state.strands is not None, app.messages


def test_frame_the_hair_and_zoom_toward_the_cursor(app, fake_build):
    _built(app)
    app.strand_panel.key("f")  # View > Frame the hair (F)
    app.frame()
    assert not app.errors, app.errors
    b = app.session.state.strands.bounds()
    assert np.allclose(app.strand_panel.control.camera.target, b.mean(0), atol=1e-5)
    cam = app.strand_panel.control.camera
    w, h = app.strand_panel.size
    head = np.array([[0.0, 1.75, 0.0]])
    x, y = cam.project(head, (w, h))[0, :2]
    app.strand_panel.control.scroll(3, (x, y), (w, h))
    after = app.strand_panel.control.camera
    assert after.distance < cam.distance
    assert np.allclose(after.project(head, (w, h))[0, :2], (x, y), atol=2.0)  # the head stays put


def test_export_honours_the_typed_extension(app, fake_build, tmp_path):
    from hairsketch.app.documents import export_target
    from hairsketch.strands.io import load_strands

    _built(app)
    typed = export_target({"file_path_name": str(tmp_path / "hair.data.obj"), "current_filter": ".obj"})
    assert typed == str(tmp_path / "hair.data")
    assert export_target({"file_path_name": str(tmp_path / "hair"), "current_filter": ".*"}).endswith(
        "hair.obj"
    )
    assert app.export_path(typed) and len(load_strands(typed)) == len(app.session.state.strands)
    assert not app.export_path(tmp_path / "hair.xyz")
    assert "'.xyz' is not a strand format" in app.errors[-1] and not (tmp_path / "hair.xyz").exists()
    app.close_message()


def test_sketch_warnings_are_shown_on_the_panel(app):
    _lasso(app, LASSO)
    assert app.sketch_panel.warnings == ["The mask has no strokes yet: draw a few along the hair flow"]
    img = _sketch_region(app, app.screenshot())
    yellow = (img[:40, :, 0] > 200) & (img[:40, :, 1] > 170) & (img[:40, :, 2] < 140)
    assert yellow.sum() > 50, "no warning drawn"
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])  # inside
    assert app.sketch_panel.warnings == []
    _stroke(app, [(20, 400), (30, 440), (40, 480)])  # far outside the lasso
    assert app.sketch_panel.warnings == ["1 stroke outside the mask: only strokes inside it steer the hair"]
    img = _sketch_region(app, app.screenshot())
    assert ((img[:40, :, 0] > 200) & (img[:40, :, 1] > 170) & (img[:40, :, 2] < 140)).sum() > 50


def test_status_bar_reports_and_clears(app):
    import re

    import dearpygui.dearpygui as dpg

    app.build()  # an error: red
    app.close_message()
    assert dpg.get_item_configuration(app._status)["color"][0] > 0.9
    _lasso(app, LASSO)
    assert dpg.get_value(app._status) == "sketch changed"
    assert dpg.get_item_configuration(app._status)["color"][0] < 0.9  # the stale error is gone
    app.undo()
    assert dpg.get_value(app._status).startswith("undid sketch (0 of 1")
    app.redo()
    assert dpg.get_value(app._status).startswith("redid sketch (1 of 1")
    app.strand_panel.key("r")
    app.frame()
    fps = dpg.get_value(app._fps)
    assert re.fullmatch(r"strand view \d+\.\d fps \(\d+\.\d ms\)", fps), fps


def test_back_view_follow_and_camera_saved_as_view_state(app, tmp_path):
    import dearpygui.dearpygui as dpg

    from hairsketch.app.camera import OrbitCamera
    from hairsketch.app.documents import VIEW_STATE
    from hairsketch.session.fileformat import load_session

    back = next(b for b in dpg.get_item_children(app._viewbar, 1) if dpg.get_item_label(b) == "Back")
    dpg.get_item_callback(back)(back, None, dpg.get_item_user_data(back))
    assert app.session.state.view == View(180.0)
    app.set_follow_view(True)
    app.set_view(View(90.0, 10.0))
    cam = app.strand_panel.control.camera
    assert cam.yaw == -90.0 and cam.pitch == 10.0
    app.set_follow_view(False)
    app.strand_panel.set_camera(OrbitCamera(yaw=33.0, distance=0.9))
    n = len(app.session)
    path = tmp_path / "cam.hairsession"
    assert app.save_path(path) and len(app.session) == n  # the camera is no operation
    saved = load_session(path)["meta"][VIEW_STATE]
    assert saved["camera"]["yaw"] == 33.0 and saved["camera"]["distance"] == 0.9
    app.strand_panel.set_camera(OrbitCamera())
    app.undo()
    assert app.strand_panel.control.camera == OrbitCamera()  # undo never moves the camera
    assert app.open_path(path)
    assert app.strand_panel.control.camera == OrbitCamera(yaw=33.0, distance=0.9)


def test_help_shortcuts_and_tooltips_on_every_tool(app):
    import dearpygui.dearpygui as dpg

    app.show_shortcuts()
    assert "Ctrl+Z" in _modal_text(app) and "F  frame the hair" in _modal_text(app)
    app.close_message()
    kinds = ("mvButton", "mvCheckbox", "mvRadioButton", "mvSliderFloat")
    items = [
        c
        for bar in (app._toolbar, app._viewbar)
        for c in dpg.get_item_children(bar, 1)
        if dpg.get_item_type(c).split("::")[-1] in kinds
    ]
    assert len(items) >= 14
    missing = [dpg.get_item_label(c) for c in items if c not in app._tooltips]
    assert not missing, f"no tooltip on {missing}"


# -- responsive: input by event, frames on change, GL backdrop ---------------------------------------


def test_real_mouse_keeps_a_curved_stroke_and_a_drag_over_one_slow_frame(app, display):
    import dearpygui.dearpygui as dpg

    assert app.input.threaded, "no X sampling thread"
    mouse = _FakeMouse(display)
    for _ in range(3):
        app.frame()
    vx, vy = dpg.get_viewport_pos()
    ox, oy = dpg.get_item_rect_min(app.sketch_panel.drawlist)
    app.set_tool("stroke")
    a = np.linspace(-np.pi / 2, np.pi / 2, 40)
    path = np.stack([200 + 100 * np.cos(a), 250 + 100 * np.sin(a)], 1)

    def draw(frames_between: bool):
        mouse.move(vx + ox + path[0][0], vy + oy + path[0][1])
        time.sleep(0.03)
        app.frame()  # the press is seen over the panel
        mouse.button(True)
        time.sleep(0.03)
        for x, y in path[1:]:
            mouse.move(vx + ox + x, vy + oy + y)
            time.sleep(0.012)  # no frame in between: a frame rate of ~2 fps
            if frames_between:
                app.frame()
        mouse.button(False)
        time.sleep(0.03)
        for _ in range(2):
            app.frame()
        return app.session.state.sketch.strokes[-1] / app.sketch_panel.tools.scale

    slow = draw(False)
    fast = draw(True)
    for s in (slow, fast):
        r = np.hypot(s[:, 0] - 200, s[:, 1] - 250)
        assert len(s) > 15 and np.abs(r - 100).max() < 6, "the stroke lost its curve"

    def halfway(s):  # the point at half the stroke's arclength (the two are sampled differently)
        d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(s, axis=0).T))])
        return np.array([np.interp(d[-1] / 2, d, s[:, k]) for k in (0, 1)])

    assert np.abs(halfway(slow) - halfway(fast)).max() < 8

    sx, sy = dpg.get_item_rect_min(app.strand_panel.image)
    yaw0 = app.strand_panel.control.camera.yaw
    mouse.move(vx + sx + 200, vy + sy + 200)
    time.sleep(0.03)
    app.frame()
    mouse.button(True)
    time.sleep(0.03)
    app.frame()
    for i in range(1, 11):
        mouse.move(vx + sx + 200 + 10 * i, vy + sy + 200)
        time.sleep(0.012)
    mouse.button(False)
    time.sleep(0.03)
    app.frame()
    assert app.strand_panel.control.camera.yaw == pytest.approx(yaw0 - 100 * 0.4, abs=2)


def test_an_idle_window_draws_no_frames(app, fake_build):
    from hairsketch.app.input_queue import Sample

    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    app.build()
    app.worker.wait(30)
    app.frame()  # the hair is shown; its shading starts on a thread
    app.new()  # a new session before the shading ends: nothing is left to draw
    app.strand_panel.wait_shading()
    app.run(max_seconds=0.6)  # the linger after the last change
    frames = app.run(max_seconds=1.5)
    assert frames <= 1 and app.pacer.skipped > 10  # at most the heartbeat
    app.input.push(Sample(0, 1, 1, 0))
    assert app.run(max_seconds=0.3) >= 1  # input: frames again


def test_builds_take_every_core_unless_a_button_is_held(app):
    """The window's worker keeps a core free only while the user drags or draws."""
    from hairsketch.app.input_queue import LEFT, Sample

    w = app.worker
    app.input.push(Sample(0, 1, 1, LEFT))  # a press: a drag or a stroke under way
    assert w.threads_now() == w.threads
    app.input.push(Sample(0, 2, 1, 0))  # released
    assert w.threads_now() == w.idle_threads >= w.threads
    app.input.drain()


def test_backdrop_shows_the_built_hair_at_once_from_the_gpu(app, fake_build):
    assert app.sketch_panel.gl is not None
    before = _sketch_region(app, app.screenshot())
    _built(app)
    assert not app.sketch_panel.rendering  # no CPU render thread
    app.frame()
    after = _sketch_region(app, app.screenshot())
    changed = np.abs(after - before).max(axis=2) > 30
    assert changed[150:250, 200:300].mean() > 0.3  # the hair under the lasso
    app.set_view(View(90.0))
    assert not app.sketch_panel.rendering
    side = _sketch_region(app, app.screenshot())
    assert (np.abs(side - after).max(axis=2) > 30).sum() > 2000


def test_new_hair_shows_in_the_strand_view_first_and_its_gl_backdrop_in_the_next_frame(
    app, fake_build, monkeypatch
):
    """A build's result: the frame that takes it up shows the hair in the strand view and leaves
    the sketch backdrop to the next frame, which draws it with GL (no CPU strand render anywhere)
    and no strand frame; a view change draws its backdrop at once."""
    import dearpygui.dearpygui as dpg

    from hairsketch.app import sketch_panel as sp

    def no_cpu_render(*args, **kwargs):
        raise AssertionError("a CPU render of the backdrop")

    monkeypatch.setattr(sp, "render", no_cpu_render)
    gl, panel = app.sketch_panel.gl, app.strand_panel
    pictures = []
    real = gl.picture

    def picture(view, strands=None):
        pictures.append((view, strands))
        return real(view, strands)

    monkeypatch.setattr(gl, "picture", picture)
    prepared, prepare = [], app.worker.prepare

    def on_worker(kind, outputs):  # the new hair's upload arrays, computed on the worker's thread
        prepared.append((kind, threading.current_thread() is threading.main_thread()))
        prepare(kind, outputs)

    monkeypatch.setattr(app.worker, "prepare", on_worker)
    gate, shade = threading.Event(), panel._shade

    def held_shade(strands):  # the shading thread, held until the test lets it go
        gate.wait(10)
        shade(strands)

    monkeypatch.setattr(panel, "_shade", held_shade)
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    for _ in range(2):
        app.frame()
    before = np.array(dpg.get_value(app.sketch_panel.texture)).reshape(512, 512, 4)
    pictures.clear()
    app.build()
    app.worker.wait(30)
    frames = panel.frames
    app.frame()  # takes up the result
    hair = app.session.state.strands
    assert hair is not None and panel.strands is hair and panel.frames == frames + 1
    assert app.sketch_panel.deferred and app.changed  # the loop draws the next frame at once
    assert not any(s is hair for _, s in pictures)
    assert app.shown_at is not None and prepared == [("build", False)]
    assert panel._queued is not None  # its shading waits until both panels show the hair,
    assert app._held is app.session._journal and not app._held._go.is_set()  # and so does its record
    app.frame()  # the backdrop of the new hair, and no strand frame in the same frame
    assert [(v, s is hair) for v, s in pictures] == [(View(), True)]
    assert not app.sketch_panel.deferred and panel.frames == frames + 1
    assert app.backdrop_at[0] > app.shown_at[0]
    after = np.array(dpg.get_value(app.sketch_panel.texture)).reshape(512, 512, 4)
    changed = np.abs(after - before).max(axis=2) > 0.1
    k = 512 / app.sketch_panel.size  # panel pixels -> texture pixels
    assert changed[int(150 * k) : int(250 * k), int(200 * k) : int(300 * k)].mean() > 0.1  # the hair
    assert not changed[: int(60 * k), : int(60 * k)].any()  # and nothing far from it
    assert panel._queued is None and panel.shading  # the shading started after that frame
    assert app._held is None and app.session._journal._go.is_set()  # the record is written
    app.session.flush_journal()
    app.frame()
    assert panel.frames == frames + 1  # the full frame waits for the shading (one full frame, shaded)
    gate.set()
    panel.wait_shading()
    app.frame()
    assert panel.frames == frames + 2 and not panel.last_fast  # the full, shaded frame follows
    pictures.clear()
    app.set_view(View(60.0))  # a view change: the backdrop in the same call, hair and all
    assert [(v, s is hair) for v, s in pictures] == [(View(60.0), True)]
    assert not app.sketch_panel.deferred


def test_a_build_start_is_one_frame_and_the_click_does_not_linger_into_the_build(app, fake_build):
    from hairsketch.app.input_queue import Sample

    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (245, 180), (240, 280)])
    for _ in range(3):
        app.frame()
    assert not app.changed
    fake_build["event"] = held = threading.Event()  # the build waits in its first stage
    try:
        app.input.push(Sample(time.perf_counter(), 5.0, 5.0, 0))  # the click
        app.build()
        assert app.changed and app.worker.busy  # a frame shows "Building..." and the progress bar
        assert app.run(max_seconds=0.3) == 1  # that one: no linger into the build (nor a progress frame)
        assert not app.changed
    finally:
        held.set()
    app.worker.wait(30)
    assert app.changed  # the result


def test_a_result_is_prepared_on_the_worker_and_wakes_the_loop_without_counting_as_input(fake_build):
    from hairsketch.app.input_queue import InputQueue

    q = InputQueue(None)
    w = Worker()
    w.on_result = q.wake
    seen = []

    def prepare(kind, outputs):  # runs before the result is queued; what it raises is dropped
        seen.append((kind, len(outputs["offsets"]) - 1, w.has_result))
        raise RuntimeError("ignored")

    w.prepare = prepare
    w.start("build", _sketched_state().state)
    assert q.wait_activity(60.0) and w.has_result  # woken by the result (the first start imports torch)
    assert not q.take_activity()  # not input: the window does not linger on it
    done = [e for e in _wait_events(w, "done") if e.type == "done"]
    assert len(seen) == 1 and seen[0][0] == "build" and seen[0][1] > 0 and not seen[0][2]
    assert len(done[0].op["outputs"]["offsets"]) - 1 == seen[0][1]  # the result kept


def test_worker_pins_torch_threads(monkeypatch):
    """Every core while the window is left alone, one fewer while the user works it (a button
    held), set again at each stage on the worker's thread (torch's count is per thread)."""
    torch = pytest.importorskip("torch")
    from hairsketch.app.worker import worker_threads

    assert worker_threads(2) == 1 and worker_threads(1) == 1 and worker_threads(8) == 7
    held = {"now": False}

    def fn(progress):
        seen = []
        for stage, busy in (("one", False), ("two", True), ("three", False)):
            held["now"] = busy
            progress(stage)
            seen.append(torch.get_num_threads())
        return seen

    w = Worker(threads=1, idle_threads=2)
    w.in_use = lambda: held["now"]
    w.call("count", fn)
    done = [e for e in _wait_events(w, "done") if e.type == "done"]
    assert done[0].result == [2, 1, 2]
    w.in_use = lambda: 1 / 0  # a failing check keeps the core free
    assert w.threads_now() == 1

    monkeypatch.setenv("HAIRSKETCH_WORKER_THREADS", "3")
    assert worker_threads(2) == 3
    fixed = Worker()  # the variable fixes the count, idle or not
    assert fixed.threads == fixed.idle_threads == 3


def _near(points, closed, shape, reach=2.5):
    """(h, w) bool: the pixels within ``reach`` of the polyline ``points`` (m, 2)."""
    from scipy.ndimage import distance_transform_edt

    from hairsketch.core.sketch import draw_strokes

    p = np.asarray(points, np.float64)
    line = np.vstack([p, p[:1]]) if closed else p
    on = np.abs(draw_strokes([line], shape)).sum(0) > 0
    return distance_transform_edt(~on) <= reach


def test_import_portrait_align_by_hand_accept_edit_mask_build(app, tmp_path):
    """File > Import portrait: the face box and landmarks drawn over the photo until Accept, moved,
    scaled and turned by hand; then the mask (edited with Mask -) and the photo's orientation
    glyphs, and Build on the edited mask."""
    from dataclasses import replace

    import dearpygui.dearpygui as dpg

    from hairsketch.app import layout
    from hairsketch.app.portrait_tool import WHEEL_DEGREES, WHEEL_SCALE

    pytest.importorskip("dlib")
    skimage_data = pytest.importorskip("skimage.data")
    from PIL import Image

    photo = tmp_path / "astronaut.jpg"
    Image.fromarray(skimage_data.astronaut()).save(photo, quality=92)
    app.import_portrait(str(tmp_path / "missing.jpg"))
    assert "cannot read the photo" in app.errors[-1]
    app.close_message()
    before = _sketch_region(app, app.screenshot())
    app.import_portrait(str(photo))
    _until_built(app, timeout=120)
    tool = app.aligning
    assert tool is not None and len(app.session) == 0  # nothing recorded before Accept
    assert dpg.is_item_shown(app._align_group) and "Enter accepts" in app.messages[-1][1]
    shown = _sketch_region(app, app.screenshot())
    assert np.abs(shown - before).mean() > 1.0  # the photo
    n = app.sketch_panel.size
    ov = tool.overlay()
    green = (shown[..., 1] > 200) & (shown[..., 0] < 150) & (shown[..., 2] < 180)
    box = _near(ov["box"], True, (n, n))
    assert green[box].sum() > 0.5 * box.sum() / 5 and green[~box].sum() < 0.2 * green.sum()  # the box
    yellow = (shown[..., 0] > 220) & (shown[..., 1] > 200) & (shown[..., 2] < 110)
    for x, y in ov["landmarks"]:
        assert yellow[int(y) - 2 : int(y) + 3, int(x) - 2 : int(x) + 3].any()  # each landmark

    app.sketch_event("press", 250, 250)
    app.sketch_event("drag", 262, 254)
    app.sketch_event("release", 280, 260)  # drag moves the photo, box and landmarks with it
    np.testing.assert_allclose(tool.overlay()["landmarks"] - ov["landmarks"], [[30, 10]] * 5, atol=1e-9)
    app.frame()
    moved = _sketch_region(app, app.screenshot())
    g2 = (moved[..., 1] > 200) & (moved[..., 0] < 150) & (moved[..., 2] < 180)
    shift = np.argwhere(g2).mean(0) - np.argwhere(green).mean(0)
    np.testing.assert_allclose(shift, [10, 30], atol=2.0)  # (rows, columns) on screen
    s0, a0 = tool.alignment.scale, tool.alignment.angle
    app.sketch_panel.align_wheel(2, 256, 256)
    assert tool.alignment.scale == pytest.approx(s0 * WHEEL_SCALE**2)
    app.sketch_panel.align_wheel(1, 256, 256, rotate=True)
    assert tool.alignment.angle == pytest.approx(a0 + WHEEL_DEGREES)
    app.reset_alignment()
    assert not tool.changed
    app.sketch_event("press", 100, 100)
    app.sketch_event("release", 104, 100)  # a small correction, then Enter
    corrected = tool.alignment.matrix.copy()
    app.build()  # not before Accept
    assert "Accept the photo's alignment first" in app.errors[-1] and app.aligning is not None
    app.close_message()
    layout._on_key(app, dpg.mvKey_Return)
    assert app.aligning is None and not dpg.is_item_shown(app._align_group)
    _until_built(app, timeout=120)
    st = app.session.state
    assert not app.errors[2:], app.errors
    assert st.portrait is not None and st.sketch is not None and st.sketch.mask
    np.testing.assert_allclose(st.portrait["alignment"], corrected, atol=1e-12)
    np.testing.assert_allclose(app.session.operations[-1]["params"]["alignment"], corrected, atol=1e-12)
    assert "photo aligned" in app.messages[-1][1]

    # the automatic mask is the sketch's, with the photo's root-to-tip map drawn as glyphs
    app.set_photo_opacity(0.0)
    assert app.sketch_panel.glyphs is not None
    with_glyphs = _sketch_region(app, app.screenshot())
    app.set_show_photo_orientation(False)
    without = _sketch_region(app, app.screenshot())
    white = lambda img: (img.min(axis=2) > 245).sum()  # noqa: E731  the glyphs' tip dots
    assert white(with_glyphs) > white(without) + 100
    app.set_show_photo_orientation(True)

    mask0 = st.sketch.rasterize()[1]
    app.set_tool("mask_sub")
    rows = np.nonzero(mask0.any(1))[0]
    cut_y = (rows.min() + rows.max()) / 2 * n / 128  # the lower half of the mask
    _lasso(app, [(0, cut_y), (n - 1, cut_y), (n - 1, n - 1), (0, n - 1)])
    mask1 = app.session.state.sketch.rasterize()[1]
    assert 0 < mask1.sum() < mask0.sum() and not (mask1 & ~mask0).any()
    app.config = replace(app.config, roots=300)
    app.build()
    _until_built(app, timeout=120)
    assert not app.errors[2:], app.errors
    op = app.session.operations[-1]
    assert op["kind"] == "build" and len(app.session.state.strands) > 50
    ori = np.abs(op["outputs"]["orientation"]).sum(0) > 0
    assert ori.any() and not (ori & ~mask1).any()  # the photo's map on the edited mask

    # Esc drops a photo being placed; nothing is recorded
    count = len(app.session)
    app.import_portrait(str(photo))
    _until_built(app, timeout=120)
    assert app.aligning is not None
    layout._on_key(app, dpg.mvKey_Escape)
    assert app.aligning is None and len(app.session) == count


def test_side_photo_placed_by_hand_drives_the_update(app, tmp_path):
    """A side photo: no face is found, so it is placed centred to align by hand; accepted in the
    side view, it drives the Update there (the photo's map is V2VNet's input, not S2ONet's)."""
    from dataclasses import replace

    from hairsketch.core.bust import Bust
    from hairsketch.core.images import save_png
    from hairsketch.core.render import RenderConfig, render
    from hairsketch.strands.styles import generate_style
    from hairsketch.strands.styles.held_out import HELD_OUT_SEED

    pytest.importorskip("dlib")
    bust, side = Bust.default(), View(90.0)
    strands, _ = generate_style("shoulder_straight", HELD_OUT_SEED, 2000, 100, bust)
    photo = tmp_path / "side.png"
    cfg = RenderConfig(size=512, supersample=1, bust_color=(0.6, 0.42, 0.32), background=(0.25, 0.3, 0.35))
    save_png(photo, render(strands, bust, side, cfg))
    app.config = replace(app.config, roots=300)
    _lasso(app, LASSO)
    app.set_tool("stroke")
    _stroke(app, [(250, 100), (255, 180), (262, 270)])
    app.build()
    _until_built(app, timeout=120)
    assert app.session.state.strands is not None, app.errors
    app.set_view(side)
    app.import_portrait(str(photo))
    _until_built(app, timeout=120)
    tool = app.aligning
    assert tool is not None and tool.box is None and "no face found" in app.messages[-1][1]
    np.testing.assert_allclose(tool.alignment.matrix, [[0.25, 0, 0], [0, 0.25, 0]])  # centred, exact here
    app.accept_alignment()
    _until_built(app, timeout=120)
    st = app.session.state
    assert not app.errors, app.errors
    assert st.view == side and st.portrait is not None and st.sketch.mask
    import dearpygui.dearpygui as dpg

    assert dpg.get_item_configuration(app._build_button)["label"] == "Update"
    app.build()
    _until_built(app, timeout=120)
    assert not app.errors, app.errors
    op = app.session.operations[-1]
    mask = st.sketch.rasterize()[1]
    assert op["kind"] == "edit" and app.session.state.edited
    np.testing.assert_array_equal(op["outputs"]["orientation"][:, mask], st.portrait["orientation"][:, mask])


# -- fast frames on a slow renderer --------------------------------------------------------------


def test_new_hair_shows_in_a_fast_frame_first_then_in_full_and_orbit_frames_are_fast(app):
    from hairsketch.app import strand_panel as sp

    panel = app.strand_panel
    hair = Strands.from_array(
        np.stack([np.linspace([x, 0.1, HAIR_Z], [x, -0.1, HAIR_Z], 8) for x in np.linspace(-0.1, 0.1, 40)])
    )
    bg = np.array(panel.renderer.style.background) * 255

    def lit(buffer, w, h):  # pixels away from the background colour
        img = buffer.reshape(h, w, 4)[..., :3] * 255
        return int((np.abs(img - bg).max(axis=2) > 30).sum())

    w, h = panel.size
    sw, sh = -(-w // sp.FAST_SCALE), -(-h // sp.FAST_SCALE)
    panel.frame_ms = sp.SLOW_FRAME_MS + 50  # as measured on a slow (software) renderer
    empty = lit(panel._buffer, w, h)
    panel.set_strands(hair)
    panel.wait_shading()  # its shading is taken up by the next frame
    app.frame()
    assert panel.last_fast and panel._shown_texture == panel.fast_texture
    assert panel.renderer.read().shape == (sh, sw, 3)
    assert lit(panel._fast_buffer, sw, sh) > 0.15 * empty / sp.FAST_SCALE**2  # bust and hair, half size
    assert panel.needs_draw  # the full hair follows on the next frame
    app.frame()
    assert not panel.last_fast and panel._shown_texture == panel.texture and not panel.needs_draw
    assert panel.renderer.read().shape == (h, w, 3)
    # orbiting: fast frames while the drag lasts, the full frame when it ends
    panel.frame_ms = sp.SLOW_FRAME_MS + 50
    panel.control.press(0, w / 2, h / 2)
    panel.control.drag(w / 2 + 40, h / 2, h)
    panel._dirty = True
    app.frame()
    assert panel.last_fast
    panel.control.release()
    app.frame()
    assert not panel.last_fast and panel._shown_texture == panel.texture
    # a fast renderer never draws fast frames: new hair shows in full at once
    panel.frame_ms = 1.0
    panel.set_strands(Strands.from_array(hair.points.reshape(40, 8, 3)[::2].copy()))
    panel.wait_shading()
    app.frame()
    assert not panel.last_fast and not panel.needs_draw
