"""Growth guided by the input view's map at its own resolution (``ImageGuide``, ``ContourConfig.detail``)."""

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from hairsketch.core.field import FieldSampler
from hairsketch.core.frame import HALF, IMAGE_SIZE
from hairsketch.models.contour import ContourConfig, constrain
from hairsketch.strands.growth import GrowthConfig, GrowthError, Volume, grow_from_points
from hairsketch.strands.growth_volume import ImageGuide

D, H, W = HALF.grid_shape
S = IMAGE_SIZE


def _field(direction):
    f = np.zeros((3, D, H, W), np.float32)
    f[:] = np.asarray(direction, np.float32)[:, None, None, None]
    return f


def _wiggle(amplitude_deg: float, period_px: float) -> np.ndarray:
    """(2, S, S): down, turning left and right with the image row, ``period_px`` a wave."""
    rows = np.arange(S, dtype=np.float64)[:, None] + np.zeros((1, S))
    a = np.radians(amplitude_deg) * np.sin(2 * np.pi * rows / period_px)
    return np.stack([np.sin(a), -np.cos(a)]).astype(np.float32)


def _map_at(ori: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) the map bilinear between pixel centres at world points (N, 3), zero beyond it."""
    uv = HALF.world_to_pixel(points, S)
    rc = np.stack([uv[:, 1] - 0.5, uv[:, 0] - 0.5])
    return np.stack([map_coordinates(c, rc, order=1, mode="constant") for c in ori], axis=1)


def test_sample_takes_the_maps_xy_in_guided_cells_and_keeps_z_and_length():
    field = _field([0.0, -0.6, 0.8])
    cells = np.zeros((D, H, W), bool)
    cells[:, :, : W // 2] = True  # the left half of the box is guided
    ori = _wiggle(50.0, 7.0)
    vol = Volume(field, None, ImageGuide(ori, cells))
    rng = np.random.default_rng(0)
    lo, hi = HALF.lo + HALF.cell, HALF.hi - HALF.cell  # away from the edge, where |v| fades
    pts = lo + rng.random((4000, 3)) * (hi - lo)
    vals, _ = vol.sample(np.ascontiguousarray(pts.T, np.float32))
    c, _ = HALF.world_to_cell(pts)
    guided = cells[tuple(c.T)]
    assert 0.3 < guided.mean() < 0.7
    plain = FieldSampler(field, HALF)(pts)
    np.testing.assert_allclose(vals[:3, ~guided].T, plain[~guided], atol=2e-5)
    m = _map_at(ori, pts[guided])
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    np.testing.assert_allclose(vals[:2, guided].T, 0.6 * m, atol=2e-4)
    np.testing.assert_allclose(vals[2, guided], 0.8, atol=2e-5)


def test_where_the_map_is_empty_or_cancels_the_field_keeps_its_own():
    field = _field([0.0, -1.0, 0.0])
    ori = np.zeros((2, S, S), np.float32)
    ori[0, :, 1::2] = 1.0  # +x and -x in alternate pixel columns: cancels between their centres
    ori[0, :, 0::2] = -1.0
    ori[:, S // 2 :] = 0.0  # nothing drawn in the lower half
    vol = Volume(field, None, ImageGuide(ori, np.ones((D, H, W), bool)))
    x = HALF.pixel_to_world_xy(np.array([[10.0, 20.0], [10.0, 100.0]]), S)  # between two columns
    pts = np.c_[x, np.full(2, HALF.center[2])]
    vals, _ = vol.sample(np.ascontiguousarray(pts.T, np.float32))
    np.testing.assert_allclose(vals[:3].T, [[0.0, -1.0, 0.0]] * 2, atol=1e-6)


def test_strands_follow_a_wiggle_finer_than_a_cell():
    """A map that turns 35 degrees left and right every 3 px (1.5 cells): guided strands follow
    it segment by segment; the cell-mean field alone (straight down here) does not."""
    field = _field([0.0, -1.0, 0.0])
    ori = _wiggle(35.0, 6.0)
    guide = ImageGuide(ori, np.ones((D, H, W), bool))
    x = np.linspace(-0.2, 0.2, 9)
    starts = np.c_[x, np.full_like(x, HALF.hi[1] - HALF.cell), np.full_like(x, HALF.center[2])]
    cfg = GrowthConfig(second_pass=None, thicken=None, step=0.25)
    for with_guide, ok in ((True, lambda e: e < 4.0), (False, lambda e: e > 15.0)):
        strands = grow_from_points(field, starts, None, None, cfg, guide if with_guide else None)
        seg = np.diff(strands.points, axis=0)
        inner = np.ones(len(seg), bool)
        inner[strands.offsets[1:-1] - 1] = False  # not across two strands
        mid = 0.5 * (strands.points[:-1] + strands.points[1:])[inner]
        m = _map_at(ori, mid)
        n = np.linalg.norm(m, axis=1)
        on = n > 0.5  # inside the image (the last step may end past its edge)
        assert on.mean() > 0.95
        d = seg[inner, :2] / np.linalg.norm(seg[inner, :2], axis=1, keepdims=True)
        err = np.degrees(np.arccos(np.clip((d * m).sum(1)[on] / n[on], -1, 1)))
        assert ok(err.mean()), (with_guide, err.mean())
        np.testing.assert_allclose(strands.points[:, 2], HALF.center[2], atol=1e-5)  # z is the field's
        tips = strands.points[strands.offsets[1:] - 1]
        assert np.all(tips[:, 1] < HALF.lo[1] + HALF.cell)  # each grew down to the box's floor


@pytest.mark.parametrize(
    "ori, cells, what",
    [
        (np.zeros((2, 100, 100)), np.ones((D, H, W), bool), "multiple of"),
        (np.zeros((3, S, S)), np.ones((D, H, W), bool), "multiple of"),
        (np.zeros((2, S, S)), np.ones((D, H, W - 1), bool), "cells must be"),
        (np.full((2, S, S), np.nan), np.ones((D, H, W), bool), "NaN"),
    ],
)
def test_bad_guides_are_clear_errors(ori, cells, what):
    with pytest.raises(GrowthError, match=what):
        Volume(_field([0.0, -1.0, 0.0]), None, ImageGuide(ori, cells))


def test_constrain_names_the_cells_it_steered_and_its_guide_keeps_to_the_mask():
    raw = np.zeros((3, D, H, W), np.float32)
    raw[1] = -0.9
    mask = np.zeros((S, S), bool)
    mask[:, : S // 2] = True
    ori = np.zeros((2, S, S), np.float32)
    ori[0] = 1.0
    bust_z = np.full((H, W), -np.inf)
    bust_z[: H // 2] = HALF.center[2]
    c = constrain(raw, 0.5, mask, ori, bust_z, ContourConfig())
    took = np.isclose(c.field[0], 1.0, atol=1e-6)  # the map's +x
    np.testing.assert_array_equal(c.steered, took)
    assert took[:, :, : W // 2].any() and not took[:, :, W // 2 :].any()
    guide = c.guide(ori, mask)
    np.testing.assert_array_equal(guide.orientation[0], mask.astype(np.float32))
    assert guide.cells is c.steered
    assert not constrain(raw, 0.5, mask, ori, bust_z, ContourConfig(steer=False)).steered.any()
