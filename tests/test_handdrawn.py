"""Hand-drawn-like sketches, lasso masks as the union of their loops, and the v2 view sampler."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy import ndimage

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View, world_to_pixel_dirs
from hairsketch.core.handdrawn import HandConfig, hand_sketch, lasso_from_mask, mask_outlines
from hairsketch.core.raster import hair_maps
from hairsketch.core.sketch import _fill_simple, fill_polygons, polygon_loops
from hairsketch.dataset.samples import YAW_BUCKETS, SampleConfig, random_views, yaw_bucket
from hairsketch.strands.styles import generate_style

CASES = (("bob", 0.0), ("long_wavy", 30.0), ("layered", -90.0), ("long_draped", 180.0), ("loose_waves", 60.0))


@functools.cache
def maps(family: str, yaw: float):
    bust = Bust.default()
    strands, _ = generate_style(family, 0, n_strands=2500, n_vertices=60, bust=bust)
    view = View(yaw=yaw)
    m = hair_maps(strands.rotated(view), size=128, occluder_z=bust.front_z(view, 128))
    return m.orientation, m.mask


def _even_odd(poly, shape):
    out = np.zeros(shape, bool)
    _fill_simple(np.asarray(poly, np.float64), out)
    return out


def _winding(poly, shape) -> np.ndarray:
    """(H, W) int winding number of the closed polygon about each pixel centre (summed angles)."""
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]] + 0.5
    p = np.asarray(poly, np.float64)
    a = p[:, None, None, :] - np.stack([u, v], -1)[None]
    b = np.roll(p, -1, axis=0)[:, None, None, :] - np.stack([u, v], -1)[None]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = (a * b).sum(-1)
    return np.rint(np.arctan2(cross, dot).sum(0) / (2 * np.pi)).astype(int)


def _stroke_angles(stroke: np.ndarray, orientation: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per segment, degrees between the stroke and the map at (the nearest mask pixel to) it."""
    near = ndimage.distance_transform_edt(~mask, return_distances=False, return_indices=True)
    d = np.diff(stroke, axis=0)
    mid = 0.5 * (stroke[1:] + stroke[:-1])
    r = np.clip(mid[:, 1].astype(int), 0, mask.shape[0] - 1)
    c = np.clip(mid[:, 0].astype(int), 0, mask.shape[1] - 1)
    r, c = near[0][r, c], near[1][r, c]
    m = world_to_pixel_dirs(np.stack([orientation[0][r, c], orientation[1][r, c]], axis=-1))
    cos = np.sum(d * m, 1) / np.maximum(np.linalg.norm(d, axis=1) * np.linalg.norm(m, axis=1), 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_hand_sketches_have_the_stated_shape():
    o, m = maps("long_wavy", 30.0)
    kinds, counts, covers = set(), [], []
    for seed in range(12):
        h = hand_sketch(o, m, seed)
        kinds.add(h.kind)
        counts.append(len(h.strokes))
        covers.append(h.coverage)
        assert 3 <= len(h.strokes) <= 12 and 0.3 <= h.coverage <= 1.0
        assert h.kind == ("hand" if h.coverage >= 0.6 else "partial")
        assert all(10 + 1 <= len(p) <= 30 + 3 for p in h.lasso)  # 10-30 points plus the overshoot
    assert kinds == {"hand", "partial"}
    assert max(counts) - min(counts) >= 4


def test_hand_strokes_follow_the_true_map_within_20_degrees():
    means = []
    outline = off = 0
    for family, yaw in CASES:
        o, m = maps(family, yaw)
        for seed in range(6):
            h = hand_sketch(o, m, seed)
            outline += len(h.outline)
            off += len(h.off_mask)
            ang = [_stroke_angles(s, o, m) for i, s in enumerate(h.strokes) if i not in h.off_mask]
            means.append(np.concatenate(ang).mean())
    print(f"hand strokes vs the true map: mean {np.mean(means):.1f} deg (worst sketch {max(means):.1f}); "
          f"{outline} outline strokes, {off} off-mask strokes left out")  # fmt: skip
    assert np.mean(means) <= 20.0
    assert outline > 0 and off > 0


def test_hand_strokes_are_wobbly_and_unevenly_spaced():
    o, m = maps("bob", 0.0)
    cfg = HandConfig(jitter=(2.0, 2.0), outline_share=(0.0, 0.0), off_mask=0.0)
    h = hand_sketch(o, m, 3, cfg)
    # the wobble: strokes are not the smooth traced curves (second differences a little noisy)
    wiggle = np.concatenate([np.linalg.norm(np.diff(s, 2, axis=0), axis=1) for s in h.strokes if len(s) > 4])
    assert wiggle.mean() > 0.01


def test_off_mask_strokes_leave_the_mask():
    o, m = maps("bob", 0.0)
    h = hand_sketch(o, m, 1, HandConfig(off_mask=1.0))
    (i,) = h.off_mask
    tip = h.strokes[i][-1]
    r, c = int(tip[1]), int(tip[0])
    outside = not (0 <= r < 128 and 0 <= c < 128) or not ndimage.binary_dilation(m, iterations=2)[r, c]
    assert outside


def test_lasso_masks_equal_the_union_of_their_loops():
    for family, yaw in CASES:
        _, m = maps(family, yaw)
        for seed in range(5):
            lasso = lasso_from_mask(m, seed, HandConfig(crossing=1.0))
            union = np.zeros(m.shape, bool)
            for poly in lasso:
                for loop in polygon_loops(poly):
                    union |= _even_odd(loop, m.shape)
                # an even-odd fill of the raw lasso never holds more than the union
                assert not (_even_odd(poly, m.shape) & ~fill_polygons([poly], m.shape)).any()
            np.testing.assert_array_equal(fill_polygons(lasso, m.shape), union)
            for poly in lasso:  # everything the lasso winds around, once or more, is kept
                assert union[_winding(poly, m.shape) != 0].all()
            iou = (union & m).sum() / (union | m).sum()
            assert iou > 0.5, iou  # a rough lasso, but of this hair


def test_a_self_crossing_or_overshooting_lasso_loses_no_area():
    square = np.array([[10, 10], [50, 10], [50, 50], [10, 50]], float)
    full = fill_polygons([square], (64, 64))
    # overshoot: the lasso runs on past its start along the first edge, and back in a little
    over = np.concatenate([square, [[10, 10], [30, 10], [32, 14]]])
    assert _even_odd(over, (64, 64)).sum() < full.sum()  # even-odd would cut the overlap out
    np.testing.assert_array_equal(fill_polygons([over], (64, 64)) & full, full)
    # two turns around (a spiral lasso): even-odd empties the doubly covered part
    twice = np.concatenate([square, square * 0.9 + 3.0])
    w = _winding(twice, (64, 64))
    assert (np.abs(w) == 2).any() and not _even_odd(twice, (64, 64))[np.abs(w) == 2].any()
    assert fill_polygons([twice], (64, 64))[w != 0].all()
    # a figure eight: both lobes
    eight = np.array([[10, 10], [30, 30], [50, 10], [50, 50], [30, 30], [10, 50]], float)
    loops = polygon_loops(eight)
    assert len(loops) >= 2
    m = fill_polygons([eight], (64, 64))
    assert m[30, 12] and m[30, 48]  # left and right lobes
    # a loop inside a loop of the other orientation (nonzero winding would drop it)
    inner = np.array([[20, 20], [20, 40], [40, 40], [40, 20]], float)
    both = np.concatenate([square, [[10, 10]], inner, [[20, 20]]])
    assert fill_polygons([both], (64, 64))[30, 30]


def test_mask_outlines_go_round_the_mask():
    m = np.zeros((20, 20), bool)
    m[4:12, 5:15] = True
    (loop,) = mask_outlines(m)
    assert loop[:, 0].min() == pytest.approx(5.0) and loop[:, 0].max() == pytest.approx(15.0)
    assert np.array_equal(fill_polygons([loop], m.shape), m)


def test_the_view_sampler_covers_the_full_circle_with_the_stated_weights():
    cfg = SampleConfig(views=20001)
    views = random_views(np.random.default_rng(0), cfg)[1:]  # view 0 is the front
    yaw = np.array([v.yaw for v in views])
    assert yaw.min() >= -180 and yaw.max() <= 180
    hist = np.histogram(yaw, bins=36, range=(-180, 180))[0]
    assert hist.min() > 0  # every 10 degrees of the circle is drawn
    share = {b: np.mean([yaw_bucket(y) == b for y in yaw]) for b, _, _ in YAW_BUCKETS}
    for (b, _, _), w in zip(YAW_BUCKETS, cfg.yaw_weights, strict=True):
        assert share[b] == pytest.approx(w, abs=0.015), share
    assert np.abs([v.pitch for v in views]).max() <= 15 and np.abs([v.roll for v in views]).max() <= 15
    assert np.mean(yaw > 0) == pytest.approx(0.5, abs=0.02)  # both sides
    # v1: the paper's +-30
    old = random_views(np.random.default_rng(0), SampleConfig.v1(views=500))[1:]
    assert max(abs(v.yaw) for v in old) <= 30
