"""Sketch tracing on synthetic orientation maps, and the random-selection ablation sketch."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hairsketch.core.frame import FULL, View
from hairsketch.core.sketch import Sketch
from hairsketch.core.strands import Strands
from hairsketch.core.trace import TraceConfig, random_selection_strokes, trace_sketch, trace_to_sketch

N = 96
V, U = np.mgrid[0:N, 0:N] + 0.5  # pixel centres (v, u)


def _uniform(deg=30.0):
    a = np.radians(deg)
    return np.stack([np.full((N, N), np.cos(a)), np.full((N, N), np.sin(a))])


def _vortex():
    x, y = U - N / 2, -(V - N / 2)  # world axes: y up
    r = np.hypot(x, y)
    return np.stack([-y / r, x / r])  # counter-clockwise in world axes


def _turning():
    a = np.radians(-90.0 * U / N)  # +x at the left edge, turning to -y (down) at the right
    return np.stack([np.cos(a), np.sin(a)])


DISK = (U - N / 2) ** 2 + (V - N / 2) ** 2 < 40**2
RECT = (U > 10) & (U < 80) & (V > 20) & (V < 90)
FLOWS = {"uniform": _uniform(), "vortex": _vortex(), "turning": _turning()}
MASKS = {"disk": DISK, "rect": RECT}


def _segment_agreement(strokes, o):
    """(M,) cosines between each segment's world tangent and the unit map at its midpoint."""
    out = []
    for s in strokes:
        d = np.diff(s, axis=0)
        t = np.stack([d[:, 0], -d[:, 1]], axis=1)  # pixel (du, dv) -> world (x, y up)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        c = np.floor(0.5 * (s[1:] + s[:-1])).astype(int)
        p = o[:, c[:, 1], c[:, 0]].T
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        out.append(np.sum(t * p, axis=1))
    return np.concatenate(out)


@pytest.mark.parametrize("mask_name", MASKS)
@pytest.mark.parametrize("flow", FLOWS)
def test_traced_strokes_follow_the_map_inside_the_mask(flow, mask_name):
    o, m = FLOWS[flow], MASKS[mask_name]
    cfg = TraceConfig(spacing=8.0)
    strokes = trace_sketch(o, m, rng=3, config=cfg)
    assert len(strokes) >= 5
    for s in strokes:
        assert s.dtype == np.float64 and s.ndim == 2 and s.shape[1] == 2 and len(s) >= 2
        c = np.floor(s).astype(int)
        assert np.all(m[c[:, 1], c[:, 0]]), "a stroke vertex left the mask"
        assert np.linalg.norm(np.diff(s, axis=0), axis=1).sum() >= cfg.min_length
    cos = _segment_agreement(strokes, o)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).mean() < 25.0
    # root to tip: along the map, not reversed, for every stroke
    for s in strokes:
        assert _segment_agreement([s], o).mean() > 0.5
    # even cover: no mask pixel is far from a stroke
    gap = cKDTree(np.concatenate(strokes)).query(np.stack([U[m], V[m]], axis=1))[0]
    assert gap.max() <= 1.5 * cfg.spacing


def test_uniform_flow_gives_straight_strokes_at_the_map_angle():
    strokes = trace_sketch(_uniform(20.0), DISK, rng=0)
    for s in strokes:
        d = s[-1] - s[0]
        ang = np.degrees(np.arctan2(-d[1], d[0]))
        assert abs(ang - 20.0) < 4.0  # not snapped to 0 or 45 degrees


def test_stroke_count_is_controllable():
    for n in (1, 5, 20):
        strokes = trace_sketch(FLOWS["turning"], DISK, rng=1, config=TraceConfig(n_strokes=n))
        assert len(strokes) == n
    few = trace_sketch(FLOWS["uniform"], DISK, rng=1, config=TraceConfig(spacing=20.0))
    many = trace_sketch(FLOWS["uniform"], DISK, rng=1, config=TraceConfig(spacing=6.0))
    assert len(few) < len(many)
    capped = trace_sketch(FLOWS["uniform"], DISK, rng=1, config=TraceConfig(spacing=4.0, max_strokes=7))
    assert len(capped) == 7


@pytest.mark.parametrize("flow", ["vortex", "turning"])
def test_strokes_are_spread_not_clumped(flow):
    spacing = 12.0
    strokes = trace_sketch(FLOWS[flow], DISK, rng=2, config=TraceConfig(spacing=spacing))
    # every vertex keeps half the spacing from every other stroke (less the pixel rounding of D)
    for i, a in enumerate(strokes):
        others = np.concatenate([b for j, b in enumerate(strokes) if j != i])
        assert cKDTree(others).query(a)[0].min() >= 0.5 * spacing - 1.5


def test_determinism_per_seed():
    a = trace_sketch(FLOWS["vortex"], DISK, rng=7)
    b = trace_sketch(FLOWS["vortex"], DISK, rng=np.random.default_rng(7))
    c = trace_sketch(FLOWS["vortex"], DISK, rng=8)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert len(a) != len(c) or not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_empty_mask_or_empty_map_gives_no_strokes():
    assert trace_sketch(FLOWS["uniform"], np.zeros((N, N), bool), rng=0) == []
    assert trace_sketch(np.zeros((2, N, N)), DISK, rng=0) == []
    assert trace_sketch(FLOWS["uniform"], DISK, rng=0, config=TraceConfig(n_strokes=0)) == []
    bad = FLOWS["uniform"].copy()
    bad[:, 40:44, :] = np.nan  # non-finite values count as no direction
    bad[:, 60, 30] = np.inf
    strokes = trace_sketch(bad, DISK, rng=0)
    c = np.floor(np.concatenate(strokes)).astype(int)
    assert strokes and not np.any((c[:, 1] >= 40) & (c[:, 1] < 44))
    tiny = np.zeros((N, N), bool)
    tiny[10, 10:13] = True  # shorter than min_length
    assert trace_sketch(FLOWS["uniform"], tiny, rng=0) == []


def test_walk_stops_at_a_direction_discontinuity():
    # a parting: left half flows up, right half flows down; no stroke crosses the middle column
    o = np.zeros((2, N, N))
    o[0] = 0.2
    o[1] = np.where(U < N / 2, 1.0, -1.0)
    o /= np.linalg.norm(o, axis=0)
    for s in trace_sketch(o, RECT, rng=0, config=TraceConfig(spacing=6.0)):
        side = s[:, 0] < N / 2
        assert side.all() or not side.any()


def test_bad_inputs_raise_value_error():
    with pytest.raises(ValueError, match="orientation"):
        trace_sketch(np.zeros((3, 8, 8)), np.ones((8, 8), bool))
    with pytest.raises(ValueError, match="orientation"):
        trace_sketch(np.zeros((2, 8, 8)), np.ones((8, 9), bool))
    with pytest.raises(ValueError, match="spacing"):
        TraceConfig(spacing=0.0)
    with pytest.raises(ValueError, match="n_strokes"):
        TraceConfig(n_strokes=-1)


def test_trace_to_sketch_keeps_the_mask_exactly():
    sk = trace_to_sketch(FLOWS["turning"], DISK, view=View(yaw=30.0), rng=4)
    assert isinstance(sk, Sketch) and sk.image_size == (N, N) and sk.view == View(yaw=30.0)
    sketch_map, mask = sk.rasterize(N)
    assert np.array_equal(mask, DISK)
    strokes = trace_sketch(FLOWS["turning"], DISK, rng=4)
    assert len(sk.strokes) == len(strokes)
    assert all(np.array_equal(a, b) for a, b in zip(sk.strokes, strokes, strict=True))
    on = np.abs(sketch_map).sum(0) > 0
    assert on.any() and np.all(DISK[on])
    # the rasterized stroke tangents agree with the map
    o = FLOWS["turning"]
    assert np.mean(np.sum(sketch_map[:, on] * o[:, on], axis=0)) > 0.95
    assert Sketch.from_json(sk.to_json()).equals(sk)


# -- random selection ---------------------------------------------------------------
def _vertical_strands():
    """Five straight strands hanging down in front of the box centre, root at the top."""
    c = FULL.center
    xs = c[0] + np.linspace(-0.15, 0.15, 5)
    ys = np.linspace(c[1] + 0.2, c[1] - 0.6, 20)  # the lower part leaves the box
    return Strands.from_list([np.stack([np.full(20, x), ys, np.full(20, c[2])], 1) for x in xs])


def test_random_selection_projects_chosen_strands():
    strands = _vertical_strands()
    strokes = random_selection_strokes(strands, 3, rng=0)
    assert len(strokes) == 3
    all_uv = [FULL.world_to_pixel(s) for s in strands]
    for st in strokes:
        assert np.all((st >= 0) & (st < 128))
        # each stroke is the inside part of one strand's projection, root first
        match = [uv for uv in all_uv if np.allclose(uv[: len(st)], st)]
        assert len(match) == 1
        assert st[0, 1] < st[-1, 1]  # root above tip on screen
    assert len({round(float(s[0, 0]), 6) for s in strokes}) == 3  # distinct strands


def test_random_selection_clips_and_handles_counts():
    strands = _vertical_strands()
    strokes = random_selection_strokes(strands, 99, rng=1, size=64)
    assert len(strokes) == 5
    for st in strokes:
        assert st[:, 1].max() < 64 and len(st) < 20  # the part below the image is cut
    assert random_selection_strokes(strands, 0, rng=1) == []
    assert random_selection_strokes(Strands.empty(), 4, rng=1) == []
    # a rotated view: strokes lie where the rotated strands project
    view = View(yaw=90.0)
    rotated = strands.rotated(view)
    st = random_selection_strokes(rotated, 5, rng=2)
    uv = np.concatenate([FULL.world_to_pixel(s) for s in rotated])
    assert cKDTree(uv).query(np.concatenate(st))[0].max() < 1e-9
