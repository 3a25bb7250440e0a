"""Input by event: every pointer move between frames reaches the tools, at any frame rate (no window)."""

import numpy as np

from hairsketch.app.input_queue import LEFT, RIGHT, InputQueue, PointerTracker, Sample
from hairsketch.app.redraw import FramePacer
from hairsketch.app.sketch_tools import SketchTools
from hairsketch.app.viewer import OrbitControl


def recorded_stroke(n=300, duration=1.2):
    """A quick curved stroke as the sampling thread records it (250 Hz): a half circle (radius
    120 px, centre (256, 256) in panel pixels) drawn in ``duration`` seconds, pressed at the
    first sample and released after the last."""
    t = np.linspace(0.0, duration, n)
    a = np.linspace(-np.pi / 2, np.pi / 2, n)
    xs, ys = 256 + 120 * np.cos(a), 256 + 120 * np.sin(a)
    out = [Sample(float(ti), float(x), float(y), LEFT) for ti, x, y in zip(t, xs, ys, strict=True)]
    return out + [Sample(duration + 0.001, float(xs[-1]), float(ys[-1]), 0)]


def replay(samples, fps, per_frame=False):
    """The stroke the tools get when frames come at ``fps`` and each frame drains the queue
    (``per_frame``: the old way, only the pointer where it is when the frame runs)."""
    q, tracker = InputQueue(None), PointerTracker(LEFT)
    tools = SketchTools(tool="stroke", panel_size=512)
    i, t, result = 0, 0.0, None
    while i < len(samples):
        t += 1.0 / fps
        while i < len(samples) and samples[i].t <= t:
            q.push(samples[i])
            i += 1
        batch = q.drain()
        if per_frame and batch:
            batch = batch[-1:] if batch[-1].buttons or len(batch) == 1 else [batch[-2], batch[-1]]
        for what, x, y, _ in tracker.feed(batch, (0, 0), lambda x, y: True):
            if what == "press":
                tools.press(x, y)
            elif what == "drag":
                tools.drag(x, y)
            else:
                result = tools.release(x, y)
    return result.strokes[-1]


def _distance_to_circle(stroke, k=1.0):
    """Max distance (panel px) of the stroke's polyline (sketch px, ``k`` sketch px per panel px)
    from the arc, along its segments."""
    p = np.asarray(stroke) / k
    u = np.linspace(0, 1, 21)[:, None, None]
    dense = (p[:-1] + u * (p[1:] - p[:-1])).reshape(-1, 2)
    return np.abs(np.hypot(dense[:, 0] - 256, dense[:, 1] - 256) - 120).max()


def test_a_fast_curved_stroke_keeps_its_shape_at_2_fps():
    samples = recorded_stroke()
    k = SketchTools(panel_size=512).scale
    slow, fast = replay(samples, 2), replay(samples, 60)
    assert np.array_equal(slow, fast)  # the same events, whatever the frame rate
    assert _distance_to_circle(slow, k) < 1.0 and len(slow) > 50
    # read once per frame, as before, the 2 fps stroke is three chords cutting across the circle
    old = replay(samples, 2, per_frame=True)
    assert len(old) <= 4 and _distance_to_circle(old, k) > 15


def test_a_drag_turns_by_the_whole_path_at_any_frame_rate():
    samples = [Sample(0.0, 200, 200, LEFT)] + [Sample(0.01 * i, 200 + 5 * i, 200, LEFT) for i in range(1, 21)]
    samples.append(Sample(0.3, 300, 200, 0))
    from hairsketch.app.camera import OrbitCamera

    c = OrbitControl(OrbitCamera(), OrbitCamera())
    tracker = PointerTracker(LEFT | RIGHT)
    for what, x, y, _ in tracker.feed(samples, (0, 0), lambda x, y: True):  # all in one slow frame
        c.press(0, x, y) if what == "press" else c.drag(x, y, 600)
        if what == "release":
            c.release()
    assert abs(c.camera.yaw - (-100 * 0.4)) < 1e-6


def test_tracker_presses_only_where_accepted_and_reports_the_button():
    t = PointerTracker(LEFT | RIGHT)
    assert t.feed([Sample(0, 5, 5, RIGHT)], (0, 0), lambda x, y: False) == []
    assert t.feed([Sample(0, 5, 5, RIGHT)], (0, 0), lambda x, y: True)[0] == ("press", 5, 5, RIGHT)
    ev = t.feed([Sample(0, 15, 25, RIGHT), Sample(0, 15, 25, 0)], (10, 20), lambda x, y: True)
    assert ev == [("drag", 5, 5, RIGHT), ("release", 5, 5, RIGHT)] and t.down is None


class _Source:
    def __init__(self):
        self.pos, self.key = (0, 0, 0), bytes(32)

    def pointer(self):
        return self.pos

    def keys(self):
        return self.key


def test_sampling_thread_collects_moves_and_notes_activity():
    import time

    src = _Source()
    q = InputQueue(src, active_hz=500, idle_hz=500)
    q.start()
    try:
        for i in range(1, 6):
            src.pos = (10 * i, 0, LEFT)
            time.sleep(0.03)
        src.key = bytes([1]) + bytes(31)
        time.sleep(0.03)
    finally:
        q.stop()
    xs = [s.x for s in q.drain()]
    assert xs[:1] == [0.0] and xs[-5:] == [10.0, 20.0, 30.0, 40.0, 50.0]
    assert q.take_activity() and not q.take_activity()


def test_frame_pacer_draws_only_when_something_happens():
    p = FramePacer(linger=0.5, busy_hz=4.0, heartbeat=5.0)
    assert p.due(0.0)  # the first frame
    p.drew(0.0)
    assert not p.due(0.1) and not p.due(4.9)  # idle: nothing to draw
    assert p.due(1.0, activity=True) and p.due(1.4)  # input, then a linger
    p.drew(1.4)
    assert not p.due(1.6)
    assert not p.due(1.5, busy=True) and p.due(1.7, busy=True)  # a build: the progress bar at 4 Hz
    assert p.due(2.0, dirty=True)  # something to show: one frame, no linger
    p.drew(2.0)
    assert not p.due(2.1)
    assert p.due(9.0)  # the heartbeat
    p.drew(9.0)
    assert p.due(10.0, activity=True)  # a click on Build: its frame, and no linger into the build
    p.drew(10.0)
    assert not p.due(10.05, busy=True) and p.due(10.3, busy=True)  # the progress bar's frames only
    p.drew(10.3)
    assert p.due(12.0, activity=True, busy=True)  # input during a build: its frame, no linger
    p.drew(12.0)
    assert not p.due(12.05, busy=True)
    assert p.due(13.0, activity=True)  # idle again: the whole linger
    p.drew(13.0)
    assert p.due(13.4) and not p.due(13.6)
