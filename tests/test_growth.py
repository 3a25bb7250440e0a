import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.field import FieldSampler, OrientationField
from hairsketch.core.frame import FULL, HALF
from hairsketch.core.raster import voxelize
from hairsketch.core.strands import Strands
from hairsketch.strands.growth import (
    Collider,
    GrowthConfig,
    GrowthError,
    SecondPassConfig,
    Volume,
    grow_from_points,
    grow_strands,
    scalp_start,
    trace,
    turn_rule,
)
from hairsketch.strands.io import load_strands
from hairsketch.strands.simple_grower import reference_grow, simple_config, simple_grow_strands

ONE_PASS = GrowthConfig(second_pass=None)


def flow_field(box, fn):
    """A field (3, D, H, W) float32 of the unit vectors fn(cell centres (..., 3)) (..., 3)."""
    v = np.array(fn(box.cell_centers()), dtype=np.float64)
    v /= np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    return np.ascontiguousarray(np.moveaxis(v, -1, 0), dtype=np.float32)


def two_flows(box, x0, a, b):
    """Direction a where x < x0, b elsewhere."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return flow_field(box, lambda c: np.where(c[..., :1] < x0, a, b))


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def falling(bust):
    """A tiny falling style on HALF: roots lift off the scalp, then fall; its field."""
    roots, normals = bust.scalp_roots(600, seed=7)
    s = np.linspace(0.0, 0.25, 60)[None, :, None]
    lift = np.minimum(s, 0.015)
    pts = roots[:, None] + normals[:, None] * lift + np.array([0.0, -1.0, 0.0]) * np.maximum(s - 0.015, 0.0)
    pts = bust.project_out(pts.reshape(-1, 3).astype(np.float64), 0.004).reshape(pts.shape)
    truth = Strands.from_array(pts)
    return truth, voxelize(truth, HALF)


def occupied(field):
    """(D, H, W) bool: the cells of a field (3, D, H, W) that growth counts as hair."""
    return np.einsum("cdhw,cdhw->dhw", field, field) >= 0.5


def assert_rooted_outside(bust, strands, cfg):
    """Every strand starts on one of the config's scalp roots, and no other vertex is in the bust."""
    roots, _ = scalp_start(bust, cfg)
    d = np.linalg.norm(strands.roots[:, None].astype(np.float64) - roots[None], axis=2).min(axis=1)
    assert d.max() < 1e-6
    inner = np.ones(strands.n_points, bool)
    inner[strands.offsets[:-1]] = False
    assert bust.sdf(strands.points[inner]).min() >= 0.0


# -- the turn rule -----------------------------------------------------------------
@pytest.mark.parametrize("angle, stop, mean", [(30, False, False), (100, False, True), (160, True, False)])
def test_turn_rule(angle, stop, mean):
    prev = np.array([[1.0], [0.0], [0.0]])
    t = np.radians(angle)
    d = np.array([[np.cos(t)], [np.sin(t)], [0.0]])
    out, s, m = turn_rule(d, prev, 150.0, 60.0)
    assert s[0] == stop and m[0] == mean
    expect = unit(d[:, 0] + prev[:, 0]) if mean else d[:, 0]
    np.testing.assert_allclose(out[:, 0], expect, atol=1e-12)


def test_turn_rule_without_mean_and_at_reversal():
    prev = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    d = np.array([[np.cos(np.radians(100)), -1.0], [np.sin(np.radians(100)), 0.0], [0.0, 0.0]])
    out, stop, mean = turn_rule(d, prev, 150.0, None)
    np.testing.assert_allclose(out, d)
    assert not mean.any() and list(stop) == [False, True]
    _, stop, mean = turn_rule(d, prev, 180.0, 60.0)  # an exact reversal has no mean: it stops
    assert list(stop) == [False, True] and list(mean) == [True, False]


# -- analytic flows ------------------------------------------------------------------
def test_straight_flow_gives_straight_strands():
    field = flow_field(HALF, lambda c: np.broadcast_to([0.0, -1.0, 0.0], c.shape))
    starts = np.array([[0.0, 1.9, 0.0], [0.1, 1.8, -0.1], [-0.2, 1.7, 0.2]])
    s = grow_from_points(field, starts)
    for i, strand in enumerate(s):
        assert len(strand) > 10
        np.testing.assert_allclose(
            strand[:, [0, 2]], starts[i, [0, 2]][None].repeat(len(strand), 0), atol=1e-5
        )
        steps = -np.diff(strand[:, 1])
        np.testing.assert_allclose(steps[:-1], 0.75 * HALF.cell, rtol=1e-4)
        assert 0 < steps[-1] <= 0.75 * HALF.cell * (1 + 1e-4)
        # it ends where the field fades at the bottom of the box
        assert abs(strand[-1, 1] - HALF.lo[1]) < 0.4 * HALF.cell


def test_hems_end_between_voxels_not_on_their_steps():
    """A downward flow over a hem that steps one cell every 4 columns: the strands' ends lie on
    a ramp (the trilinear |v| = 0.5 level), not on the voxel staircase."""
    c = HALF.cell_centers()
    field = flow_field(HALF, lambda c: np.broadcast_to([0.0, -1.0, 0.0], c.shape))
    col = np.floor((c[..., 0] - HALF.lo[0]) / HALF.cell)
    hem = 1.5 + HALF.cell * np.floor((col - 20) / 4)  # y of the hem, one cell lower every 4 columns
    field[:, c[..., 1] < hem] = 0.0
    x = HALF.lo[0] + HALF.cell * np.linspace(21.0, 38.0, 120)
    starts = np.stack([x, np.full_like(x, 1.8), np.full_like(x, 0.0)], 1)

    def biggest_jump(level):  # cells, between strands 1/7 cell apart; one level for all
        cfg = GrowthConfig(second_pass=None, end_level=level, end_spread=0.0)
        s = grow_from_points(field, starts, config=cfg)
        assert len(s) == len(starts)
        return np.abs(np.diff(s.tips[:, 1])).max() / HALF.cell

    stepped, smooth = biggest_jump(None), biggest_jump(0.5)
    assert stepped >= 1.0  # a voxel's step (and the step lattice's 0.75 on top)
    assert smooth < 0.65 * stepped


def test_spread_end_levels_unlock_the_tips_from_the_voxel_rows():
    """A flat hem (the field empty below one plane between cell rows), strands started off one
    step lattice: one end level puts every tip at the same height, on the cells' boundary; spread
    levels scatter the tips over most of a cell about it, each strand at its own fixed level."""
    from hairsketch.strands.growth import end_levels

    c = HALF.cell_centers()
    field = flow_field(HALF, lambda c: np.broadcast_to([0.0, -1.0, 0.0], c.shape))
    field[:, c[..., 1] < 1.5] = 0.0
    x = HALF.lo[0] + HALF.cell * np.linspace(21.0, 38.0, 200)
    y = 1.8 + HALF.cell * np.random.default_rng(0).random(200)  # starts off one step lattice
    starts = np.stack([x, y, np.full_like(x, 0.0)], 1)

    def tips(spread):
        s = grow_from_points(field, starts, config=GrowthConfig(second_pass=None, end_spread=spread))
        assert len(s) == len(starts)
        return s.tips[:, 1] / HALF.cell

    one, spread = tips(0.0), tips(0.8)
    assert np.ptp(one) < 0.1  # locked: every tip on one height, the cells' boundary
    assert 0.6 < np.ptp(spread) < 1.2  # over most of a cell about it
    assert np.histogram(spread, bins=4)[0].min() > 15  # spread out, not in clumps
    lv = end_levels(np.arange(1000), GrowthConfig())
    assert 0.1 - 1e-9 <= lv.min() and lv.max() <= 0.9 and abs(lv.mean() - 0.5) < 0.01
    with pytest.raises(GrowthError, match="end_spread"):
        GrowthConfig(end_level=0.2, end_spread=0.8)


def helix_field(c, axis, pitch):
    r = c[..., [0, 2]] - axis
    t = np.stack([-r[..., 1], np.zeros(r.shape[:-1]), r[..., 0]], axis=-1)  # about +y
    t /= np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)
    return t + np.array([0.0, -pitch, 0.0])


def test_helix_flow_gives_helices():
    axis, pitch, radius = np.array([0.0, 0.0]), 0.4, 7 * FULL.cell
    field = flow_field(FULL, lambda c: helix_field(c, axis, pitch))
    start = np.array([[radius, 1.9, 0.0]])
    drift = {}
    for second_order in (True, False):
        cfg = GrowthConfig(second_pass=None, second_order=second_order, max_length=120.0)
        s = grow_from_points(field, start, config=cfg)
        p = s.strand(0).astype(np.float64)
        assert (s.lengths[0] / np.sqrt(1 + pitch**2)) / (2 * np.pi * radius) > 2.0  # turns
        r = np.linalg.norm(p[:, [0, 2]] - axis, axis=1)
        drift[second_order] = np.abs(r - radius).max() / FULL.cell
        # the analytic helices fall ``pitch`` per unit of travel around the axis, at any radius
        fall = (p[0, 1] - p[-1, 1]) / np.linalg.norm(np.diff(p[:, [0, 2]], axis=0), axis=1).sum()
        assert abs(fall - pitch) < 0.01
    assert drift[True] < 0.3  # cells, over two turns
    assert drift[True] < 0.2 * drift[False]  # the Adams-Bashforth step drifts far less than Euler's


# -- sharp turns --------------------------------------------------------------------
def test_reversal_stops_the_strand():
    x0 = 0.0
    field = two_flows(HALF, x0, [1, 0, 0], [-1, 0, 0])
    # the interpolated field flips halfway between the last +x and the first -x cell centre
    xs = HALF.cell_centers()[0, 0, :, 0]
    flip = 0.5 * (xs[xs < x0].max() + xs[xs >= x0].min())
    start = np.array([[-0.2, 1.6, 0.0]])
    for cfg in (ONE_PASS, simple_config()):
        p = grow_from_points(field, start, config=cfg).strand(0)
        assert np.all(np.diff(p[:, 0]) > 0)  # never turned back
        # it stops at the first vertex past the flip, where the field turned by 180 degrees
        assert flip < p[-1, 0] < flip + 0.75 * HALF.cell + 1e-6


def test_mean_rule_at_a_sharp_turn():
    # down-right, then up-right past x0: a 145 degree turn, below the stop angle
    a, b = unit([0.3, -0.95, 0.0]), unit([0.3, 0.95, 0.0])
    field = two_flows(HALF, 0.0, a, b)
    start = np.array([[-0.05, 1.7, 0.0]])
    ours = grow_from_points(field, start).strand(0).astype(np.float64)
    simple = grow_from_points(field, start, config=simple_config()).strand(0)
    assert simple[:, 0].max() < 1.0 * HALF.cell  # the simple grower stops at the turn
    assert ours[:, 0].max() > 5 * HALF.cell  # ours turns and goes on along b
    seg = unit(np.diff(ours, axis=0))
    assert seg[-1] @ b > 0.999
    d = unit(FieldSampler(field, HALF)(ours))
    big = 0
    for k in range(1, len(ours) - 1):  # where the field turned by more than 60 degrees: the mean
        if d[k] @ seg[k - 1] < np.cos(np.radians(60)):
            big += 1
            assert seg[k] @ unit(d[k] + seg[k - 1]) > 0.9999
    assert big >= 1
    assert np.min(np.einsum("ij,ij->i", seg[1:], seg[:-1])) > np.cos(np.radians(76))


# -- the bust and the scalp --------------------------------------------------------------
def test_strands_stay_out_of_the_bust_and_start_on_the_scalp(bust):
    down = flow_field(HALF, lambda c: np.broadcast_to([0.0, -1.0, 0.0], c.shape))  # straight into the head
    cfg = GrowthConfig(n_roots=500, second_pass=None)
    s = grow_strands(down, bust, cfg)
    assert len(s) > 300
    offset = cfg.bust_offset * HALF.cell
    inner = np.ones(s.n_points, bool)
    inner[s.offsets[:-1]] = False
    assert bust.sdf(s.points[inner]).min() >= 0.9 * offset
    assert bust.sdf(s.roots).min() >= 0.0
    assert bust.is_scalp(s.roots, tol=1e-3).all()
    roots, _ = scalp_start(bust, cfg)
    d = np.linalg.norm(s.roots[:, None].astype(np.float64) - roots[None], axis=2).min(axis=1)
    assert d.max() < 1e-6


def test_second_pass_covers_more_and_roots_on_the_scalp(bust, falling):
    truth, field = falling
    occ = occupied(field)
    cfg = GrowthConfig(n_roots=150, seed=3)
    one = grow_strands(field, bust, GrowthConfig(n_roots=150, seed=3, second_pass=None))
    both = grow_strands(field, bust, cfg)

    def coverage(s):
        return (occupied(voxelize(s, HALF)) & occ).sum() / occ.sum()

    assert len(both) > len(one)
    assert coverage(both) > coverage(one) + 0.02
    assert bust.is_scalp(both.roots, tol=1e-3).all()
    assert_rooted_outside(bust, both, cfg)


def test_direct_second_pass_keeps_candidates_that_reach_the_scalp(bust, falling):
    """Few roots and guides: candidates that trace back to the scalp by themselves are kept with
    their nearest root (``direct``), not dropped for want of a guide; every new strand starts on
    a scalp root and stays out of the bust."""
    truth, field = falling
    occ = occupied(field)
    plain = grow_strands(field, bust, GrowthConfig(n_roots=40, seed=3))
    cfg = GrowthConfig(n_roots=40, seed=3, second_pass=SecondPassConfig(direct=True))
    direct = grow_strands(field, bust, cfg)

    def coverage(s):
        return (occupied(voxelize(s, HALF)) & occ).sum() / occ.sum()

    assert len(direct) > len(plain) and coverage(direct) > coverage(plain) + 0.02
    assert_rooted_outside(bust, direct, cfg)


def test_attach_joins_a_candidate_to_the_nearest_strand_far_enough_from_its_root():
    """A candidate whose root-side end lies near a good strand's vertex, with tangents that agree,
    joins that strand there; not near its root, not at a sharp angle, not out of reach."""
    from hairsketch.strands.second_pass import _Nearest

    down = np.array([0.0, -1.0, 0.0])
    good = Strands.from_list(
        [np.outer(np.arange(40), down) * 0.01, np.outer(np.arange(40), down) * 0.01 + [1, 0, 0]]
    )
    near = _Nearest(good)

    def cand(start, direction):
        return np.asarray(start) + np.outer(np.arange(6), direction) * 0.01

    c = Strands.from_list(
        [
            cand([0.02, -0.30, 0.0], down),  # beside vertex 30 of strand 0, same way: joins
            cand([1.02, -0.02, 0.0], down),  # beside strand 1's second vertex: too near its root
            cand([0.02, -0.30, 0.0], [1.0, 0.0, 0.0]),  # at a right angle to it
            cand([0.20, -0.30, 0.0], down),  # 20 cm off
        ]
    )
    hit, sid, j = near.attach(c, radius=0.05, angle=45.0, low=10)
    assert hit.tolist() == [True, False, False, False]
    assert sid[0] == 0 and j[0] == 30


def test_attach_covers_more_and_keeps_every_strand_rooted(bust, falling):
    truth, field = falling
    occ = occupied(field)
    plain = grow_strands(
        field, bust, GrowthConfig(n_roots=40, seed=3, second_pass=SecondPassConfig(attach=None))
    )
    cfg = GrowthConfig(n_roots=40, seed=3)  # attach: 6 cells by default
    attached = grow_strands(field, bust, cfg)

    def coverage(s):
        return (occupied(voxelize(s, HALF)) & occ).sum() / occ.sum()

    assert len(attached) > len(plain) and coverage(attached) > coverage(plain)
    assert_rooted_outside(bust, attached, cfg)


def test_thicken_makes_thin_cells_solid_with_rooted_clones_inside_the_hair(bust, falling):
    from hairsketch.strands.thicken import ThickenConfig, crossings

    _, field = falling
    occ = occupied(field)
    plain_cfg = GrowthConfig(n_roots=60, seed=3, thicken=None)
    cfg = GrowthConfig(n_roots=60, seed=3, thicken=ThickenConfig(thin=4, least=1))
    plain, thick = grow_strands(field, bust, plain_cfg), grow_strands(field, bust, cfg)
    vol = Volume(field, bust)

    def thin_cells(s):  # hair cells fewer than 4 strands cross, of the hair cells some strand crosses
        c = crossings(
            s.strand_index, vol.padded_cells(np.ascontiguousarray(s.points.T)), vol.valid_padded.size
        )
        crossed = vol.valid_padded & (c > 0)
        return (crossed & (c < 4)).sum() / crossed.sum()

    assert len(thick) > len(plain)
    np.testing.assert_array_equal(thick.points[: plain.n_points], plain.points)  # the clones come after
    assert thin_cells(plain) > 0.3 and thin_cells(thick) < 0.5 * thin_cells(plain)
    assert_rooted_outside(bust, thick, cfg)
    # the clones keep to the hair: off the scalp (where more roots lift through more empty cells),
    # hardly a cell outside the field's beyond the plain strands'
    off_scalp = bust.sdf(HALF.cell_centers().reshape(-1, 3)).reshape(occ.shape) > 3 * HALF.cell
    outside = lambda s: (occupied(voxelize(s, HALF)) & ~occ & off_scalp).sum()  # noqa: E731
    assert outside(thick) <= outside(plain) + 0.002 * occ.sum()


def test_thicken_leaves_a_lone_strand_alone_by_default(bust, falling):
    """A cell one strand crosses may hold a stray (a flyaway over the face), not a lock: by default
    (``least`` 2) only cells that two or more strands cross are made solid."""
    from hairsketch.strands.thicken import ThickenConfig, thicken

    _, field = falling
    cfg = GrowthConfig(n_roots=400, seed=3, second_pass=None, thicken=None)
    one = grow_strands(field, bust, cfg).subset(np.array([0]))
    roots, _ = scalp_start(bust, cfg)
    vol, collider = Volume(field, bust), Collider(bust, cfg.bust_offset * HALF.cell)

    def clones(tk):
        return thicken(vol, one, roots, collider, tk, cfg.step, cfg.min_length, cfg.seed)

    assert len(clones(ThickenConfig())) == 0
    lone = clones(ThickenConfig(least=1))
    assert len(lone) == ThickenConfig().thin - 1  # one strand: the thin count less itself
    assert (
        np.linalg.norm(lone.roots[:, None].astype(np.float64) - roots[None], axis=2).min(axis=1).max() < 1e-6
    )


def test_thicken_config_is_checked():
    from hairsketch.strands.thicken import ThickenConfig

    for kw in ({"thin": 0}, {"max_new": -1}, {"spread": float("nan")}, {"ramp": -1.0}, {"end": -0.5}):
        with pytest.raises(ValueError, match="thicken"):
            ThickenConfig(**kw)


def test_direct_join_runs_from_the_root_in_steps_outside_the_bust(bust, falling):
    from scipy.spatial import cKDTree

    from hairsketch.strands.second_pass import _direct

    _, field = falling
    cfg = GrowthConfig(n_roots=200, seed=3)
    roots, normals = scalp_start(bust, cfg)
    vol = Volume(field, bust)
    collider = Collider(bust, cfg.bust_offset * HALF.cell)
    down = np.array([0.0, -1.0, 0.0])
    near = roots[5] + 3 * HALF.cell * normals[5]  # 3 cells off the scalp, above root 5
    far = roots[9] + 12 * HALF.cell * normals[9]
    cand = Strands.from_list([near + np.outer(np.arange(8), down) * 0.5 * HALF.cell, far + 0 * down[None]])
    got, kept = _direct(vol, collider, cand, roots, cKDTree(roots), 4 * HALF.cell, cfg.step * HALF.cell)
    assert len(got) == 1 and kept.tolist() == [0]  # the far candidate reaches no root
    s = got.strand(0)
    root = roots[np.argmin(np.linalg.norm(roots - near, axis=1))]
    np.testing.assert_allclose(s[0], root, atol=1e-6)
    np.testing.assert_allclose(s[-8:], cand.strand(0), atol=1e-6)  # the candidate itself, kept
    assert np.linalg.norm(np.diff(s, axis=0), axis=1).max() <= cfg.step * HALF.cell * 1.01
    assert bust.sdf(s[1:]).min() >= 0.0


def test_growth_follows_a_voxelized_style(bust, falling):
    truth, field = falling
    s = grow_strands(field, bust, GrowthConfig(n_roots=300))
    assert len(s) > 200
    assert abs(s.points[:, 1].min() - truth.points[:, 1].min()) < HALF.cell  # as long as the truth

    def down(st):  # the mean downward tangent where the truth falls, or lies on the shoulders
        return -st.tangents[st.points[:, 1] < 1.6, 1].mean()

    assert down(s) > 0.95 and abs(down(s) - down(truth)) < 0.03


# -- the reference and the sampler ------------------------------------------------------
def test_reference_grower_matches_the_vectorized_one(bust, falling):
    _, field = falling
    cfg = GrowthConfig(n_roots=300, second_pass=None)
    ref = reference_grow(field, bust, cfg, limit=40)
    vol = Volume(field, bust)
    roots, normals = scalp_start(bust, cfg)
    got = trace(
        vol,
        roots[:40],
        normals[:40],
        cfg,
        lift=True,
        collider=Collider(bust, 0.2 * HALF.cell),
        min_vertices=4,
    )
    assert len(ref) > 20
    np.testing.assert_array_equal(np.diff(got.offsets), ref.counts)
    assert np.abs(got.points - ref.points).max() < 1e-3 * HALF.cell


def test_volume_sample_equals_field_sampler_and_bust_distance(bust, falling):
    _, field = falling
    rng = np.random.default_rng(0)
    pts = HALF.lo + rng.random((3000, 3)) * (HALF.hi - HALF.lo)
    vol = Volume(field, bust)
    vals, cells = vol.sample(np.ascontiguousarray(pts.T, dtype=np.float32))
    np.testing.assert_allclose(vals[:3].T, FieldSampler(field, HALF)(pts), atol=2e-5)
    occ = np.einsum("cdhw,cdhw->dhw", field, field) >= 0.5
    c, inside = HALF.world_to_cell(pts)
    expect = inside & occ[tuple(np.clip(c, 0, np.array(HALF.grid_shape) - 1).T)]
    np.testing.assert_array_equal(vol.valid_padded[cells], expect)
    roots, normals = scalp_start(bust, GrowthConfig(n_roots=500))
    near = roots + normals * rng.uniform(-0.01, 0.01, (len(roots), 1))
    col = Collider(bust, 0.001)
    np.testing.assert_allclose(col.distance(near.T), bust.sdf(near), atol=1e-6)
    pushed = col.push(near.T).T
    assert bust.sdf(pushed).min() >= 0.001
    far = bust.sdf(near) >= 0.001
    np.testing.assert_array_equal(pushed[far], near[far])


# -- edge cases and errors ------------------------------------------------------------------
def test_empty_and_invalid_fields_give_nothing(bust):
    zero = np.zeros((3, *HALF.grid_shape), np.float32)
    assert len(grow_strands(zero, bust, GrowthConfig(n_roots=200))) == 0
    weak = zero.copy()
    weak[1] = -0.6  # |v|^2 = 0.36 < 0.5: no valid cell
    assert len(grow_strands(weak, bust, GrowthConfig(n_roots=200))) == 0
    assert len(grow_strands(OrientationField(zero), bust, GrowthConfig(n_roots=200))) == 0
    assert len(simple_grow_strands(zero, bust, GrowthConfig(n_roots=200))) == 0


def test_bad_fields_raise_clear_errors(bust):
    f = np.zeros((3, *HALF.grid_shape), np.float32)
    f[0, 3, 4, 5] = np.nan
    with pytest.raises(GrowthError, match="1 NaN"):
        grow_strands(f, bust)
    with pytest.raises(GrowthError, match="shape"):
        grow_strands(np.zeros((2, 4, 4, 4), np.float32), bust)
    with pytest.raises(GrowthError, match="neither full"):
        grow_strands(np.zeros((3, 4, 4, 4), np.float32), bust)
    with pytest.raises(GrowthError, match="floats"):
        grow_strands(np.zeros((3, *HALF.grid_shape), np.int32), bust)


@pytest.mark.parametrize(
    "kw", [{"step": 1.0}, {"step": 0.0}, {"n_roots": 0}, {"mean_angle": 200.0}, {"max_length": -1}]
)
def test_bad_configs_raise(kw):
    with pytest.raises(GrowthError):
        GrowthConfig(**kw)


# -- the command line ---------------------------------------------------------------------------
def test_grow_command_reads_npz_and_mat(tmp_path, falling, capsys):
    _, field = falling
    f = OrientationField(field)
    f.save(tmp_path / "field.npz")
    f.to_mat(tmp_path / "field.mat")
    for name in ("field.npz", "field.mat"):
        out = tmp_path / f"{name}.obj"
        assert main(["grow", str(tmp_path / name), "-o", str(out), "--roots", "200"]) == 0
        s = load_strands(out)
        assert len(s) > 100
    assert "strands" in capsys.readouterr().out
    assert main(["grow", str(tmp_path / "missing.npz"), "-o", str(tmp_path / "x.obj")]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "field.txt").write_text("nope")
    assert main(["grow", str(tmp_path / "field.txt"), "-o", str(tmp_path / "x.obj")]) == 2
    assert ".npz" in capsys.readouterr().err


def test_second_pass_seeds_the_cells_asked_for_first(bust, falling):
    """Cells no strand reached, asked for first (the strokes' cells): many get a strand through
    them, each starting on a scalp root."""
    _, field = falling
    cfg = GrowthConfig(n_roots=40, seed=3)
    plain = grow_strands(field, bust, cfg)
    reached = occupied(voxelize(plain, HALF))
    todo = np.argwhere(occupied(field) & ~reached)
    rng = np.random.default_rng(0)
    pick = todo[rng.choice(len(todo), size=min(60, len(todo)), replace=False)]
    asked = HALF.grid_to_world(pick.astype(np.float64))
    seeded = grow_strands(field, bust, cfg, first=asked)
    hit = occupied(voxelize(seeded, HALF))
    assert hit[tuple(pick.T)].mean() > 0.25 + reached[tuple(pick.T)].mean()  # 0.35 against 0
    assert_rooted_outside(bust, seeded, cfg)
