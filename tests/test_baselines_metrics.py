import numpy as np
import pytest

from hairsketch.core.metrics import angle_deg, field_metrics, map_metrics, occupied
from hairsketch.models.laplace import diffuse_strokes


def _square_mask(n=32, lo=4, hi=28):
    m = np.zeros((n, n), bool)
    m[lo:hi, lo:hi] = True
    return m


def test_one_stroke_direction_fills_its_region():
    mask = _square_mask()
    sketch = np.zeros((2, 32, 32), np.float32)
    sketch[:, 16, 8:20] = np.array([0.6, 0.8], np.float32)[:, None]
    out = diffuse_strokes(sketch, mask)
    assert np.allclose(out[:, mask], np.array([[0.6], [0.8]]), atol=1e-5)
    assert not out[:, ~mask].any()


def test_two_strokes_blend_between_them_and_unreached_regions_stay_zero():
    mask = _square_mask()
    mask[:, 30:] = True  # a second region, not connected to the first
    mask[:, 28:30] = False
    sketch = np.zeros((2, 32, 32), np.float32)
    sketch[0, 5:27, 5] = 1.0  # left edge points +x
    sketch[1, 5:27, 26] = 1.0  # right edge points +y
    out = diffuse_strokes(sketch, mask)
    mid = out[:, 16, 15]
    assert mid[0] > 0.5 and mid[1] > 0.5  # halfway, both components
    assert np.allclose(np.linalg.norm(out[:, 16, 6:26], axis=0), 1.0, atol=1e-5)
    assert not out[:, :, 30:].any()  # no stroke reaches the second region


def test_no_strokes_gives_zeros_and_bad_shapes_raise():
    mask = _square_mask()
    assert not diffuse_strokes(np.zeros((2, 32, 32)), mask).any()
    with pytest.raises(ValueError, match="do not fit"):
        diffuse_strokes(np.zeros((2, 16, 16)), mask)


def test_angles_and_map_metrics():
    a = np.array([[1.0, 0.0], [0.0, 1.0]])  # (2 vectors along axis 0)
    b = np.array([[0.0, 0.0], [1.0, -1.0]])
    assert np.allclose(angle_deg(a, b, 0), [90.0, 180.0])
    assert angle_deg(np.zeros(2), np.array([1.0, 0.0]), 0) == pytest.approx(90.0)
    true = np.zeros((1, 2, 4, 4), np.float32)
    true[0, 0] = 1.0
    pred = true.copy()
    pred[0, :, 0, 0] = [0.0, 1.0]  # one pixel turned by 90 degrees
    mask = np.ones((1, 4, 4), bool)
    m = map_metrics(pred, true, mask)
    assert m["mse"] == pytest.approx(2.0 / 16) and m["angle"] == pytest.approx(90.0 / 16)
    with pytest.raises(ValueError, match="empty"):
        map_metrics(pred, true, np.zeros((1, 4, 4), bool))


def test_field_metrics():
    true = np.zeros((1, 3, 2, 2, 2), np.float32)
    true[0, 2, 0, 0, :] = 1.0  # two cells pointing +z
    pred = true.copy()
    pred[0, :, 0, 0, 1] = [1.0, 0.0, 0.0]  # one turned to +x
    pred[0, 1, 1, 1, 1] = 1.0  # one extra occupied cell
    m = field_metrics(pred, true)
    assert occupied(true).sum() == 2 and occupied(pred).sum() == 3
    assert m["iou"] == pytest.approx(2 / 3)
    assert m["angle"] == pytest.approx(45.0)
    assert m["mse"] == pytest.approx((2.0 + 1.0) / 8)
