"""The sketch panel's tools as pure state machines, driven by synthetic events (no window)."""

import numpy as np
import pytest

from hairsketch.app.sketch_tools import (
    ERASER_RADIUS,
    SKETCH_SIZE,
    SketchTools,
    arrowhead,
    point_segment_distance,
    points_in_polygon,
)
from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch


def _gesture(tools, points):
    tools.press(*points[0])
    for p in points[1:-1]:
        tools.drag(*p)
    return tools.release(*points[-1])


def _square(x0, y0, x1, y1, n=8):
    """A closed lasso path around the rectangle, densely sampled."""
    t = np.linspace(0, 1, n, endpoint=False)
    top = np.stack([x0 + (x1 - x0) * t, np.full(n, y0)], 1)
    right = np.stack([np.full(n, x1), y0 + (y1 - y0) * t], 1)
    bottom = np.stack([x1 - (x1 - x0) * t, np.full(n, y1)], 1)
    left = np.stack([np.full(n, x0), y1 - (y1 - y0) * t], 1)
    return [tuple(p) for p in np.concatenate([top, right, bottom, left, [[x0, y0]]])]


def test_mask_add_makes_a_polygon_in_the_view():
    tools = SketchTools(View(90.0))
    new = _gesture(tools, _square(100, 100, 300, 300))
    assert isinstance(new, Sketch) and new.view == View(90.0) and new.image_size == (SKETCH_SIZE, SKETCH_SIZE)
    assert len(new.mask) == 1 and len(new.strokes) == 0
    _, mask = new.rasterize(128)
    assert mask[40, 40] and mask[70, 70] and not mask[20, 20] and not mask[80, 80]
    assert tools.sketch is new and not tools.active


def test_a_click_or_a_tiny_lasso_changes_nothing():
    tools = SketchTools()
    assert _gesture(tools, [(10, 10), (10, 10)]) is None
    assert _gesture(tools, [(10, 10), (12, 10), (12, 12), (10, 10)]) is None  # 2 x 2 px: a slip
    assert len(tools.sketch.mask) == 0


def test_mask_subtract_cuts_a_hole():
    tools = SketchTools()
    _gesture(tools, _square(64, 64, 448, 448))
    tools.set_tool("mask_sub")
    new = _gesture(tools, _square(200, 200, 312, 312))
    _, mask = new.rasterize(128)
    assert mask[20, 20] and mask[100, 100]  # outside the cut: kept
    assert not mask[64, 64] and not mask[55, 70]  # inside the cut: gone
    assert 0.85 < mask.sum() / (96 * 96 - 28 * 28) < 1.15
    assert _gesture(tools, _square(0, 0, 40, 40)) is None  # cutting nothing is no edit


def test_stroke_runs_root_to_tip_and_drops_close_samples():
    tools = SketchTools(panel_size=256)  # panel pixels are 2 sketch pixels
    tools.set_tool("stroke")
    tools.press(50, 20)
    tools.drag(50.2, 20.2)  # closer than MIN_STEP: dropped
    for y in range(30, 130, 10):
        tools.drag(52, y)
    assert tools.active and len(tools.preview) == 11
    new = tools.release(54, 140)
    (s,) = new.strokes
    assert np.allclose(s[0], [100, 40]) and np.allclose(s[-1], [108, 280])  # doubled, root first
    assert np.all(np.diff(s[:, 1]) > 0)
    tools.set_tool("stroke")
    assert _gesture(tools, [(5, 5), (5, 5)]) is None  # a dot is no stroke


def test_eraser_removes_what_it_touches_and_nothing_else():
    far = np.array([[400.0, 50], [400, 200]])
    near = np.array([[100.0, 100], [100, 300]])
    poly = np.array([[200.0, 300], [300, 300], [300, 400], [200, 400]])
    sk = Sketch((SKETCH_SIZE, SKETCH_SIZE), View(), (poly,), (near, far))
    tools = SketchTools(sketch=sk)
    tools.set_tool("eraser")
    tools.press(100 + ERASER_RADIUS * 0.5, 200)  # on a stroke: this gesture erases strokes
    assert len(tools.shown.strokes) == 1  # live preview of the removal
    tools.drag(250, 350)  # over the mask: kept, strokes lie on the mask
    new = tools.release(250, 350)
    assert len(new.mask) == 1 and len(new.strokes) == 1 and np.array_equal(new.strokes[0], far)
    new = _gesture(tools, [(250, 350), (260, 360)])  # pressed off the strokes: erases the mask
    assert len(new.mask) == 0 and len(new.strokes) == 1
    assert _gesture(tools, [(20, 500), (30, 500)]) is None  # erasing empty space is no edit


def test_show_scales_a_session_sketch_and_bad_tools_are_refused():
    small = Sketch((128, 128), View(0, 20, 0), (np.array([[10.0, 10], [50, 10], [50, 50]]),))
    tools = SketchTools()
    tools.show(small, View(0, 20, 0))
    assert tools.sketch.image_size == (SKETCH_SIZE, SKETCH_SIZE)
    assert np.allclose(tools.sketch.mask[0][1], [200, 40])
    tools.show(None, View(45.0))
    assert tools.sketch.view == View(45.0) and not tools.sketch.mask
    with pytest.raises(ValueError, match="unknown sketch tool"):
        tools.set_tool("brush")


def test_geometry_helpers():
    d = point_segment_distance(
        np.array([0.0, 1]), np.array([[-1.0, 0], [5, 5]]), np.array([[1.0, 0], [6, 5]])
    )
    assert d[0] == pytest.approx(1.0) and d[1] == pytest.approx(np.hypot(5, 4))
    sq = np.array([[0.0, 0], [10, 0], [10, 10], [0, 10]])
    assert points_in_polygon(np.array([[5.0, 5], [15, 5], [-1, 5]]), sq).tolist() == [True, False, False]
    head = arrowhead(np.array([[0.0, 0], [0, 50]]), 10.0)
    assert np.allclose(head[0], [0, 50]) and np.allclose(head[1:, 1], 40) and head[1, 0] == -head[2, 0]
    assert arrowhead(np.array([[3.0, 3], [3, 3]])) is None


def test_a_view_with_hair_and_no_mask_starts_from_the_hairs_outline():
    outline = np.zeros((128, 128), bool)
    outline[20:100, 30:90] = True
    tools = SketchTools()
    tools.show(None, View(90.0), outline)
    _, mask = tools.sketch.rasterize(128)
    assert 0.95 < (mask & outline).sum() / (mask | outline).sum()  # the outline is the mask shown
    tools.set_tool("mask_sub")  # cutting from it: the outline less the cut is the sketch recorded
    cut = _gesture(tools, _square(0, 320, 512, 512))  # rows 80 and below (128 px)
    _, mask = cut.rasterize(128)
    assert mask[50, 60] and not mask[90, 60] and not mask[10, 60]
    tools.show(Sketch((128, 128), View(90.0), (np.array([[1.0, 1], [9, 1], [9, 9]]),)), View(90.0), outline)
    _, mask = tools.sketch.rasterize(128)
    assert mask[4, 4] and not mask[50, 60]  # a sketch with its own mask keeps it
    tools.show(None, View(90.0), np.zeros((128, 128), bool))
    assert not tools.sketch.mask  # no hair there: an empty mask


def test_a_stale_mask_is_shown_as_the_hairs_outline_and_its_strokes_stay():
    outline = np.zeros((128, 128), bool)
    outline[20:100, 30:90] = True
    corner, stroke = np.array([[1.0, 1], [9, 1], [9, 9]]), np.array([[50.0, 30], [50, 80]])
    old = Sketch((128, 128), View(), (corner,), (stroke,))
    tools = SketchTools()
    tools.show(old, View(), outline, stale=True)
    _, mask = tools.sketch.rasterize(128)
    assert mask[50, 60] and not mask[4, 4] and len(tools.sketch.strokes) == 1
    tools.show(old, View(), outline)  # not stale: the sketch's own mask
    _, mask = tools.sketch.rasterize(128)
    assert mask[4, 4] and not mask[50, 60]
