"""The hand alignment of an imported photo (app/portrait_tool.py) and the orientation glyphs, no window."""

from __future__ import annotations

import numpy as np
import pytest

from hairsketch.app.portrait_tool import WHEEL_DEGREES, WHEEL_SCALE, AlignTool
from hairsketch.core.frame import View
from hairsketch.tools.portrait.align import Alignment, adjust, bust_landmarks_px, fit_photo, fit_similarity

PANEL = 512.0
K = 128 / PANEL  # frame px per panel px


def _tool(view=View(), off=((0.0, 0.0), 1.0, 0.0)):
    """A tool whose detected alignment puts known photo landmarks exactly on the bust's, then
    perturbed by ``off`` = (move, scale, degrees) in the frame."""
    rng = np.random.default_rng(0)
    target = bust_landmarks_px(view)
    true = Alignment(np.array([[0.31, -0.05, 12.0], [0.05, 0.31, -7.0]]))
    inv = np.linalg.inv(np.vstack([true.matrix, [0, 0, 1]]))[:2]
    photo_pts = target @ inv[:, :2].T + inv[:, 2]
    box = np.r_[photo_pts.min(0) - 40, photo_pts.max(0) + 40] + rng.normal(0, 1, 4)
    move, scale, deg = off
    detected = adjust(true, move, scale, deg, about=tuple(target.mean(0)))
    return AlignTool(detected, box, photo_pts, view, (600, 500), PANEL), true, target


def test_drag_moves_the_photo_by_the_drag_exactly_whatever_the_samples():
    a, _, _ = _tool()
    before = a.overlay()
    a.press(100, 100)
    for t in np.linspace(0, 1, 17)[1:]:
        a.drag(100 + 50 * t**2, 100 + 20 * np.sin(3 * t))
    assert a.release(150, 120)
    after = a.overlay()
    np.testing.assert_allclose(after["landmarks"] - before["landmarks"], [[50, 20]] * 5, atol=1e-9)
    np.testing.assert_allclose(after["box"] - before["box"], [[50, 20]] * 4, atol=1e-9)
    np.testing.assert_array_equal(after["target"], before["target"])  # the bust does not move
    one, _, _ = _tool()
    one.press(100, 100)
    one.release(150, 120)
    np.testing.assert_allclose(one.alignment.matrix, a.alignment.matrix, atol=1e-12)


def test_a_drag_undoes_a_known_misplacement():
    a, true, target = _tool(off=((6.0, -4.0), 1.0, 0.0))  # 6, -4 frame px off
    assert np.abs(a.alignment.apply(a.landmarks) - target).max() > 3
    a.press(200, 200)
    a.release(200 - 6 / K, 200 + 4 / K)
    np.testing.assert_allclose(a.alignment.apply(a.landmarks), target, atol=1e-9)
    np.testing.assert_allclose(a.alignment.matrix, true.matrix, atol=1e-9)
    assert a.changed


def test_wheel_scales_about_the_pointer():
    a, _, _ = _tool()
    s0 = a.alignment.scale
    fixed = np.array([300.0, 140.0])
    inv = np.linalg.inv(np.vstack([a.alignment.matrix_for(PANEL), [0, 0, 1]]))[:2]
    under = inv[:, :2] @ fixed + inv[:, 2]  # the photo pixel under the pointer
    a.wheel(3, *fixed)
    assert a.alignment.scale == pytest.approx(s0 * WHEEL_SCALE**3, rel=1e-12)
    np.testing.assert_allclose(a.alignment.apply(under, PANEL), fixed, atol=1e-9)
    a.wheel(-3, *fixed)
    assert a.alignment.scale == pytest.approx(s0, rel=1e-12)


def test_shift_drag_turns_about_the_face_by_the_swept_angle():
    a, _, _ = _tool()
    c = a.pivot() / K  # panel px
    ang0 = a.alignment.angle
    a.press(c[0] + 80, c[1], rotate=True)
    a.drag(c[0] + 60, c[1] + 60)
    a.release(c[0], c[1] + 80)  # a quarter turn, clockwise on screen (image axes)
    assert a.alignment.angle - ang0 == pytest.approx(90.0, abs=1e-9)
    np.testing.assert_allclose(a.pivot() / K, c, atol=1e-9)  # the face's centre stays
    assert a.alignment.scale == pytest.approx(_tool()[0].alignment.scale, rel=1e-12)


def test_ctrl_wheel_turns_and_a_misturn_is_undone():
    a, true, target = _tool(off=((0.0, 0.0), 1.0, -3 * WHEEL_DEGREES))
    a.wheel(3, 10, 10, rotate=True)
    np.testing.assert_allclose(a.alignment.matrix, true.matrix, atol=1e-9)
    np.testing.assert_allclose(a.alignment.apply(a.landmarks), target, atol=1e-9)


def test_reset_params_and_no_face():
    a, _, _ = _tool(View(30.0))
    detected = a.detected
    a.press(1, 1)
    a.release(40, 9)
    a.wheel(2, 5, 5)
    assert a.changed
    p = a.params(b"jpegbytes")
    assert p["image"] == b"jpegbytes" and View.from_dict(p["view"]) == View(30.0)
    np.testing.assert_array_equal(np.asarray(p["alignment"]), a.alignment.matrix)
    a.reset()
    assert not a.changed and a.alignment is detected
    # no face: a first placement, no box or landmarks drawn, turns about the photo's centre
    b = AlignTool(fit_photo((300, 400)), photo_shape=(300, 400), panel_size=PANEL)
    ov = b.overlay()
    assert ov["box"] is None and ov["landmarks"] is None and ov["target"].shape == (5, 2)
    np.testing.assert_allclose(b.pivot(), [64, 64], atol=1e-9)  # centred in the frame
    b.wheel(1, 0, 0, rotate=True)
    np.testing.assert_allclose(b.pivot(), [64, 64], atol=1e-9)


def test_wheel_ignored_during_a_drag_and_for_no_steps():
    a, _, _ = _tool()
    m = a.alignment.matrix.copy()
    a.wheel(0, 3, 3)
    a.wheel(float("nan"), 3, 3)
    a.press(10, 10)
    a.wheel(2, 3, 3)
    np.testing.assert_array_equal(a.alignment.matrix, m)
    assert not a.release(10, 10)


def test_fit_similarity_of_the_overlay_is_the_alignment():
    """The drawn landmarks are the photo's landmarks through the alignment (same similarity)."""
    a, _, _ = _tool()
    a.press(5, 5)
    a.release(30, 60)
    ov = a.overlay()
    m = fit_similarity(a.landmarks, ov["landmarks"])
    np.testing.assert_allclose(m, a.alignment.matrix_for(PANEL), atol=1e-9)


def test_orientation_glyphs_point_root_to_tip():
    from hairsketch.app.sketch_panel import GLYPH_STEP, draw_glyphs

    ori = np.zeros((2, 128, 128), np.float32)
    ori[1, 40:48, 60:64] = -1.0  # world y-up: -1 is down the image
    rgb = np.zeros((512, 512, 3), np.uint8)
    out = draw_glyphs(rgb, ori)
    drawn = np.any(out > 0, axis=2)
    ys, xs = np.nonzero(drawn)
    assert drawn.any() and xs.min() >= 60 * 4 - 2 and xs.max() <= 64 * 4 + 2  # only in its cells
    assert ys.min() >= 40 * 4 - 2 and ys.max() <= 48 * 4 + 2
    assert len(np.unique(xs // (GLYPH_STEP * 4))) == 1 and np.ptp(xs) <= 5  # vertical lines
    white = np.all(out == 255, axis=2)
    wy = np.nonzero(white)[0]
    for cell in (40, 44):  # the tip dot is at the lower end of each glyph
        top, bot = cell * 4, (cell + GLYPH_STEP) * 4
        inside = wy[(wy >= top) & (wy < bot)]
        assert len(inside) and inside.mean() > (top + bot) / 2
