import numpy as np
import pytest

from hairsketch.core.frame import FULL, HALF, Box, View, box_for, box_for_grid, rotation_matrix


def test_box_numbers_match_the_research_frame():
    assert FULL.grid_shape == (96, 128, 128)
    assert HALF.grid_shape == (48, 64, 64)
    np.testing.assert_allclose(FULL.hi, HALF.hi)
    np.testing.assert_allclose(FULL.lo, [-0.3700396, 1.22352, -0.261034])
    np.testing.assert_allclose(FULL.hi - FULL.lo, 0.00567194 * np.array([128, 128, 96]))


@pytest.mark.parametrize("box", [FULL, HALF])
def test_world_grid_round_trip_and_cell_centres(box):
    rng = np.random.default_rng(0)
    p = box.lo + rng.random((100, 3)) * (box.hi - box.lo)
    np.testing.assert_allclose(box.grid_to_world(box.world_to_grid(p)), p, atol=1e-12)
    centres = box.cell_centers()
    assert centres.shape == box.grid_shape + (3,)
    g = box.world_to_grid(centres)
    D, H, W = box.grid_shape
    np.testing.assert_allclose(g[3, 5, 7], [3, 5, 7], atol=1e-9)
    # h = 0 is the top row (y max), d grows toward the camera (+z)
    assert centres[0, 0, 0, 1] > centres[0, H - 1, 0, 1]
    assert centres[D - 1, 0, 0, 2] > centres[0, 0, 0, 2]
    cell, inside = box.world_to_cell(centres[2, 4, 6])
    assert inside and tuple(cell) == (2, 4, 6)


def test_pixels_line_up_with_voxel_columns():
    centres = FULL.cell_centers()
    uv = FULL.world_to_pixel(centres[10, 20, 30])
    np.testing.assert_allclose(uv, [30.5, 20.5], atol=1e-9)  # u = column, v = row
    np.testing.assert_allclose(
        FULL.world_to_pixel(FULL.lo * [1, 0, 1] + [0, FULL.hi[1], 0]), [0, 0], atol=1e-9
    )
    px = FULL.pixel_centers(128)
    np.testing.assert_allclose(px[20, 30], centres[0, 20, 30, :2], atol=1e-12)
    # a 512 px image covers the same extent
    np.testing.assert_allclose(FULL.world_to_pixel(centres[0, 20, 30], 512), [122, 82], atol=1e-9)


def test_depth_normalization_spans_the_box():
    np.testing.assert_allclose(FULL.normalize_depth([FULL.lo[2], FULL.hi[2]]), [0, 1])


def test_rotation_conventions():
    r = rotation_matrix(90, 0, 0)
    np.testing.assert_allclose(r @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # face turns toward +x
    np.testing.assert_allclose(rotation_matrix(0, 90, 0) @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(rotation_matrix(0, 0, 90) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    m = rotation_matrix(20, -10, 5)
    np.testing.assert_allclose(m, rotation_matrix(0, 0, 5) @ rotation_matrix(0, -10, 0) @ rotation_matrix(20))
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)


def test_view_apply_rotates_about_the_box_centre():
    v = View(30, 10, -5)
    p = np.random.default_rng(1).random((7, 3))
    np.testing.assert_allclose(v.unapply(v.apply(p)), p, atol=1e-12)
    np.testing.assert_allclose(v.apply(FULL.center), FULL.center, atol=1e-12)
    d = v.apply_dirs([0, 0, 1])
    np.testing.assert_allclose(v.apply(FULL.center + [0, 0, 1]) - FULL.center, d, atol=1e-12)


def test_view_parsing_and_errors():
    assert View.parse("30,-10,5") == View(30, -10, 5)
    assert View.parse("90") == View(90, 0, 0)
    assert View.from_dict({"yaw": 1, "pitch": 2, "roll": 3}).to_dict() == {
        "yaw": 1.0,
        "pitch": 2.0,
        "roll": 3.0,
    }
    for bad in ["", "a,b", "1,2,3,4", "nan"]:
        with pytest.raises(ValueError, match="view"):
            View.parse(bad)
    with pytest.raises(ValueError, match="unknown view keys"):
        View.from_dict({"yaw": 0, "tilt": 1})
    with pytest.raises(ValueError, match="finite number"):
        View.from_dict({"yaw": "10"})


def test_box_lookup_errors():
    assert box_for("half") is HALF
    assert box_for_grid((96, 128, 128)) is FULL
    with pytest.raises(ValueError, match="scale"):
        box_for("quarter")
    with pytest.raises(ValueError, match="neither full"):
        box_for_grid((10, 10, 10))
    with pytest.raises(ValueError, match="square"):
        Box(shape=(10, 20, 5)).world_to_pixel(np.zeros(3))
