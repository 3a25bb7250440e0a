"""The app's edit tools as pure state machines (no window): gestures in, session operations out.

The hair is the shipped ``with_undo`` sample (4,019 strands, front view).
The state machines are fed panel pixels. The same gestures through the
window (cut, select and deform under Xvfb) are in tests/test_app.py, which
holds the one window a test process can make (dearpygui does not survive a
second context); its test uses the helpers here.
"""

from pathlib import Path

import numpy as np
import pytest
from test_strand_gl import gl  # noqa: F401  (the standalone GL context fixture)

from hairsketch.app.edit_tools import EditOp, EditTools
from hairsketch.session.fileformat import load_session
from hairsketch.session.session import Session
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import project_points

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "sessions" / "with_undo.hairsession"
PANEL = 256  # panel pixels; sketch pixels are twice these


@pytest.fixture(scope="module")
def doc():
    return load_session(SAMPLE)


@pytest.fixture
def session(doc):
    return Session.from_doc(doc)


def _tools(state, **kw) -> EditTools:
    t = EditTools(panel_size=PANEL, **kw)
    t.show(state.strands, state.selection, state.view)
    return t


def _gesture(tools, points, mode=None):
    """press, drag..., release in panel pixels; returns what release returns."""
    tools.press(*points[0], mode)
    for p in points[1:-1]:
        tools.drag(*p)
    return tools.release(*points[-1])


def _hair_xy(state) -> np.ndarray:
    """(N, 2) sketch-pixel projection of the hair's vertices in the state's view."""
    return project_points(state.strands.points, state.view, (512, 512))[0]


def _cut_line(state) -> list:
    """Panel-pixel samples of a horizontal stroke across the hair at its vertices' median height."""
    xy = _hair_xy(state)
    y = float(np.median(xy[:, 1]))
    x0, x1 = xy[:, 0].min() - 10, xy[:, 0].max() + 10
    return [(x / 2, y / 2) for x in np.linspace(x0, x1, 12)]


def _scalp_spot(state) -> tuple:
    """Panel pixels of the root nearest the camera (a root on the front of the scalp)."""
    xy, depth = project_points(state.strands.roots, state.view, (512, 512))
    i = int(np.argmax(depth))
    return xy[i, 0] / 2, xy[i, 1] / 2


# -- state machines, no window ---------------------------------------------------------------


def test_gestures_give_operations_in_sketch_pixels(session):
    st = session.state
    t = _tools(st, front_only=True)
    t.set_tool("cut")
    op = _gesture(t, [(10, 20), (60, 22), (120, 25)])
    assert op.kind == "cut" and op.params["front_only"] is True and op.params["image_size"] == [512, 512]
    assert np.allclose(op.params["stroke"], [(20, 40), (120, 44), (240, 50)])
    assert not t.active and len(t.preview) == 0
    t.set_tool("trim")
    assert _gesture(t, [(10, 10), (11, 10), (10, 11)]) is None  # a slip, not a lasso
    op = _gesture(t, [(10, 10), (80, 10), (80, 80), (10, 80)])
    assert op.kind == "trim" and "mode" not in op.params and len(op.params["lasso"]) == 4
    assert _gesture(t, [(10, 10), (80, 10), (80, 80), (10, 80)], "add").params["mode"] == "add"
    t.set_tool("select")
    t.set_brush(500.0)  # clamped
    assert t.brush == 120.0
    t.set_brush(12.0)
    op = _gesture(t, [(30, 30), (40, 30)], "add")
    assert op.kind == "select" and op.params["how"] == "scalp" and op.params["mode"] == "add"
    assert op.params["radius"] == 12.0 and np.allclose(op.params["paint"][0], [(60, 60), (80, 60)])
    assert _gesture(t, [(30, 30), (40, 30)]).params["mode"] == "replace"  # the tool's own mode
    t.set_tool("select_stroke")
    op = _gesture(t, [(30, 30), (30, 60), (32, 90)])
    assert op.params["how"] == "stroke" and len(op.params["stroke"]) == 3
    with pytest.raises(ValueError, match="unknown edit tool"):
        t.set_tool("glue")


def test_bad_input_raises_a_clear_message_and_starts_nothing(session):
    empty = EditTools(panel_size=PANEL)
    for tool in ("cut", "trim", "select", "select_stroke", "deform"):
        empty.set_tool(tool)
        with pytest.raises(ToolError, match="no hair yet"):
            empty.press(10, 10)
        assert not empty.active
    for tool in ("lengthen", "color", "curl"):
        empty.set_tool(tool)
        with pytest.raises(ToolError, match="no hair yet"):
            empty.apply()
    t = _tools(session.state)
    t.set_tool("deform")
    with pytest.raises(ToolError, match="nothing is selected"):
        t.press(100, 100)
    assert not t.active and t.release(120, 100) is None
    t.set_tool("lengthen")
    for f in (0.0, -1.0, float("nan")):
        t.factor = f
        with pytest.raises(ToolError, match="factor must be above 0"):
            t.apply()
    t.factor = 1.5
    assert t.apply() == EditOp("lengthen", {"factor": 1.5})
    t.set_tool("curl")
    assert t.apply() == EditOp("curl", {"radius": 0.006, "period": 0.025, "roundness": 1.0})
    t.curl_radius = 0.0
    with pytest.raises(ToolError, match="must be > 0 mm"):
        t.apply()
    t.curl_radius = 6.0
    t.set_tool("color")
    t.root_rgb = (1.2, 0.0, 0.0)
    with pytest.raises(ToolError, match="root colour must be three values in"):
        t.apply()
    t.root_rgb, t.tip_rgb = (0.2, 0.1, 0.0), None
    assert t.apply().params == {"root": [0.2, 0.1, 0.0], "tip": None}
    with pytest.raises(ToolError, match="texture's values"):
        t.apply(np.full((4, 4, 3), 2.0))
    t.set_tool("select")  # a texture chosen in its dialog colours, whatever tool is active
    assert t.apply(np.full((4, 4, 3), 0.5)).kind == "color"
    with pytest.raises(ValueError, match="gesture tool"):
        t.apply()
    with pytest.raises(ToolError, match="nothing is selected"):
        t.selection_op("clear")
    assert t.selection_op("invert").params == {"mode": "invert"}


def _wisp(state, brush=24.0):
    """(S,) bool: the strands a brush at the front-most root selects (T1's select_on_scalp)."""
    from hairsketch.tools.select import paint_mask, select_on_scalp

    spot = np.array(_scalp_spot(state)) * 2
    return select_on_scalp(state.strands, paint_mask([spot[None]], brush, (512, 512)), state.view)


def _handle(state, sel) -> np.ndarray:
    """Panel pixels of the selected strands' middle vertices, averaged."""
    s = state.strands
    mids = s.offsets[:-1][sel] + s.counts[sel] // 2
    return project_points(s.points[mids], state.view, (512, 512))[0].mean(axis=0) / 2


def test_deform_previews_each_drag_and_records_the_release(session):
    from hairsketch.tools.deform import deform_wisp

    st = session.state
    sel = _wisp(st)
    assert 20 < sel.sum() < len(sel) // 2
    t = _tools(st)
    t.selection = sel
    t.set_tool("deform")
    t.set_radius(60.0)
    h = _handle(st, sel)
    t.press(*h)
    assert t.active and t.preview_strands is None
    t.drag(h[0] - 10, h[1])
    first = t.preview_strands
    t.drag(h[0] - 25, h[1] - 8)
    moved = t.preview_strands
    assert moved is not first and np.array_equal(moved.offsets, st.strands.offsets)
    assert np.array_equal(moved.roots, st.strands.roots)
    rows = np.repeat(~sel, st.strands.counts)
    assert np.array_equal(moved.points[rows], st.strands.points[rows])  # unselected: bit-identical
    assert np.abs(moved.points[~rows] - st.strands.points[~rows]).max() > 0.005  # the wisp moved
    op = t.release(h[0] - 25, h[1] - 8)
    assert op.kind == "deform" and t.preview_strands is None and not t.active
    assert np.allclose(op.params["handle"], h * 2) and np.allclose(op.params["target"], (h + [-25, -8]) * 2)
    assert op.params["radius"] == 60.0
    one_shot = deform_wisp(
        st.strands, sel, st.view, (512, 512), **{k: op.params[k] for k in ("handle", "target", "radius")}
    )
    assert np.allclose(one_shot.points, moved.points, atol=1e-6)  # what is recorded is what was previewed
    t.press(*h)
    assert t.release(*h) is None  # a click without a drag moves nothing


# -- the strand view: per-vertex colours, the selection, the preview upload -------------------------


def _fan(n=6):
    """n vertical strands in front of the face, roots at the top; per-vertex colours red at the root, blue at
    the tip."""
    from hairsketch.core.strands import Strands

    t = np.linspace(0, 1, 12)[:, None]
    lines = [
        np.hstack([np.full_like(t, x), 1.75 - 0.3 * t, np.full_like(t, 0.2)])
        for x in np.linspace(-0.15, 0.15, n)
    ]
    colors = np.concatenate([np.hstack([1 - t, 0.05 + 0 * t, t]) * 0.8 for _ in range(n)])
    return Strands.from_list(lines, colors=colors, widths=0.004)


def test_strand_view_draws_vertex_colours_selection_and_previews(gl):  # noqa: F811
    from hairsketch.app.camera import OrbitCamera

    strand_gl, ctx = gl
    r = strand_gl.StrandRenderer(ctx, (160, 120), samples=0)
    cam = OrbitCamera(fov=0.0, target=(0.0, 1.6, 0.0), ortho_height=0.5)

    def frame(strands=None, selection=None, moved=None, changed=None):
        if strands is not None:
            r.set_strands(strands, None, selection)
        if moved is not None:
            r.update_points(moved, changed)
        r.render(cam)
        return r.read().astype(int)

    hair = _fan()
    img = frame(hair)
    on = img.max(axis=2) > 60
    rows = np.nonzero(on.any(axis=1))[0]
    top, bottom = img[rows[0] + 2][on[rows[0] + 2]], img[rows[-1] - 2][on[rows[-1] - 2]]
    assert (top[:, 0] > top[:, 2] + 40).all() and (
        bottom[:, 2] > bottom[:, 0] + 40
    ).all()  # root red, tip blue
    sel = np.zeros(len(hair), bool)
    sel[0] = True
    lit = frame(hair, sel)
    changed = np.abs(lit - img).max(axis=2) > 30
    cols = np.nonzero(changed.any(axis=0))[0]
    assert changed.sum() > 20 and cols.max() < 80  # only the leftmost strand, highlighted
    r.set_selection(None)
    assert np.array_equal(frame(), img)
    # a preview moves only the changed strands' vertices, as a fresh upload of the moved hair draws them
    moved = hair.with_points(
        np.where(np.repeat(sel, hair.counts)[:, None], hair.points + [0.03, 0, 0], hair.points)
    )
    assert np.array_equal(frame(moved=moved, changed=sel), frame(moved))
    assert not np.array_equal(frame(moved=moved, changed=sel), img)
    with pytest.raises(ValueError, match="same strands"):
        r.update_points(_fan(5))
    r.release()
