import numpy as np
import pytest

from hairsketch.core.frame import FULL, HALF
from hairsketch.core.raster import HairMaps, hair_maps, strand_counts, strand_mask, voxelize
from hairsketch.core.strands import Strands


# -- independent references -------------------------------------------------------
def crossed_cells(a, b, shape):
    """Cells ``[c, c+1)^K`` (K = len(shape)) that segment a -> b overlaps for > 1e-6 cells.

    Brute force over the segment's neighbourhood: one slab test per cell.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    lo = np.maximum(np.floor(np.minimum(a, b)) - 1, 0).astype(int)
    hi = np.minimum(np.floor(np.maximum(a, b)) + 2, shape).astype(int)
    grids = np.meshgrid(*[np.arange(l, h) for l, h in zip(lo, hi, strict=True)], indexing="ij")
    cells = np.stack([g.ravel() for g in grids], 1)
    if len(cells) == 0:
        return set()
    t0, t1 = np.zeros(len(cells)), np.ones(len(cells))
    for k in range(len(shape)):
        if d[k] == 0:
            inside = (cells[:, k] <= a[k]) & (a[k] < cells[:, k] + 1)
            t1 = np.where(inside, t1, -1.0)
            continue
        ta, tb = (cells[:, k] - a[k]) / d[k], (cells[:, k] + 1 - a[k]) / d[k]
        t0 = np.maximum(t0, np.minimum(ta, tb))
        t1 = np.minimum(t1, np.maximum(ta, tb))
    hit = (t1 - t0) * np.linalg.norm(d) > 1e-6
    return {tuple(c) for c in cells[hit]}


def sampled_cells(a, b, shape, step=1e-3):
    """Cells hit by dense point samples along a -> b (misses sub-``step`` corner cuts)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.ceil(np.linalg.norm(b - a) / step)) + 1
    p = np.floor(a + np.linspace(0, 1, n)[:, None] * (b - a)).astype(int)
    p = p[np.all((p >= 0) & (p < shape), axis=1)]
    return {tuple(c) for c in p}


def grid_edges(strands, box):
    """Strand vertices in grid-edge coordinates (cell k spans [k, k + 1)), float64."""
    return box.world_to_grid(strands.points.astype(np.float64)) + 0.5


def filled(field):
    return {tuple(c) for c in np.argwhere(np.any(field != 0, axis=0))}


def straight(box, g0, g1, n=6):
    """A straight strand between grid-edge points g0 and g1, cut at uneven vertices."""
    t = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(0).random(n - 2)]))
    g = np.asarray(g0) + t[:, None] * (np.asarray(g1) - np.asarray(g0))
    return Strands.from_list([box.grid_to_world(g - 0.5)])


# -- voxelize -----------------------------------------------------------------------
@pytest.mark.parametrize("box", [FULL, HALF], ids=["full", "half"])
@pytest.mark.parametrize(
    "g0, g1",
    [
        ((40.3, 50.7, 10.2), (40.3, 50.7, 60.9)),  # along w (x)
        ((12.6, 5.1, 30.4), (12.6, 33.8, 30.4)),  # along h (-y)
        ((3.2, 30.5, 30.45), (41.7, 30.5, 30.45)),  # along d (z)
        ((10.1, 20.2, 5.3), (30.7, 9.9, 44.4)),  # diagonal
        ((44.9, 2.3, 2.8), (1.4, 41.6, 40.1)),  # diagonal, every axis decreasing or not
    ],
)
def test_straight_strand_fills_exactly_the_cells_it_crosses(box, g0, g1):
    s = straight(box, g0, g1)
    field = voxelize(s, box)
    assert field.shape == (3, *box.grid_shape) and field.dtype == np.float32
    g = grid_edges(s, box)
    expect = set().union(*(crossed_cells(g[i], g[i + 1], box.grid_shape) for i in range(len(g) - 1)))
    dense = set().union(*(sampled_cells(g[i], g[i + 1], box.grid_shape) for i in range(len(g) - 1)))
    assert dense <= expect and len(expect) > 10
    assert filled(field) == expect
    p = s.points.astype(np.float64)
    u = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    cells = np.array(sorted(expect))
    vals = field[:, cells[:, 0], cells[:, 1], cells[:, 2]].T
    # float32 vertices bend the line by ~1e-5 between its segments
    np.testing.assert_allclose(vals, np.broadcast_to(u, vals.shape), atol=5e-5)


@pytest.mark.parametrize("steps", [[0.6], [6.0], [0.6, 6.0, 0.6]], ids=["short", "long", "mixed"])
def test_random_polylines_match_brute_force(steps):
    # short segments take the fast path, long ones (and their whole strand) the general one
    rng = np.random.default_rng(7)
    shape = HALF.grid_shape
    walks = [20 + np.cumsum(rng.normal(scale=st / np.sqrt(3), size=(3, 12, 3)), axis=1) for st in steps]
    s = Strands.from_array(HALF.grid_to_world(np.concatenate(walks) - 0.5))
    expect = set()
    for k in range(len(s)):
        g = grid_edges(s.subset([k]), HALF)
        expect |= set().union(*(crossed_cells(g[i], g[i + 1], shape) for i in range(len(g) - 1)))
    assert filled(voxelize(s, HALF)) == expect


def test_strand_leaving_the_box_is_clipped():
    # starts outside the box (before d = 0), ends outside (past w = W)
    s = straight(HALF, (-5.5, 10.2, 20.3), (20.2, 14.7, 80.1), n=4)
    g = grid_edges(s, HALF)
    expect = set().union(*(crossed_cells(g[i], g[i + 1], HALF.grid_shape) for i in range(len(g) - 1)))
    field = voxelize(s, HALF)
    assert filled(field) == expect and expect
    assert min(c[0] for c in expect) == 0 and max(c[2] for c in expect) == HALF.grid_shape[2] - 1


def test_weighted_average_and_cancelling_directions():
    box = HALF
    # along +w through row (h, d) = (10, 10), and along +h through the same cells' column w = 20
    a = straight(box, (10.5, 10.5, 15.0), (10.5, 10.5, 25.0), n=2)
    b = straight(box, (10.5, 5.0, 20.5), (10.5, 15.0, 20.5), n=2)
    f = voxelize(Strands.concatenate([a, b]), box)
    # the shared cell (10, 10, 20) gets one cell of +x and one cell of -y
    np.testing.assert_allclose(f[:, 10, 10, 20], np.array([1, -1, 0]) / np.sqrt(2), atol=1e-6)
    np.testing.assert_allclose(f[:, 10, 10, 17], [1, 0, 0], atol=1e-6)
    # the same path walked back cancels everywhere
    back = Strands.from_list([a.strand(0)[::-1]])
    assert not np.any(voxelize(Strands.concatenate([a, back]), box))


def test_empty_and_degenerate_strands_give_zero():
    assert not np.any(voxelize(Strands.empty(), HALF))
    p = HALF.grid_to_world(np.array([[5.2, 6.3, 7.4]]))
    one = Strands.from_list([p, np.repeat(p, 3, axis=0)])  # one vertex; repeated vertices
    assert not np.any(voxelize(one, HALF))


def test_non_finite_points_are_rejected():
    p = HALF.grid_to_world(np.array([[5.2, 6.3, 7.4], [5.2, 6.3, 9.4]]))
    p[1, 0] = np.nan
    for fn in (voxelize, hair_maps, strand_mask):
        with pytest.raises(ValueError, match="finite"):
            fn(Strands.from_list([p]))


def test_field_is_unit_where_filled():
    rng = np.random.default_rng(2)
    pts = HALF.grid_to_world(np.cumsum(rng.normal(scale=0.7, size=(5, 40, 3)), axis=1) + 24)
    f = voxelize(Strands.from_array(pts), HALF)
    n = np.linalg.norm(f, axis=0)
    assert np.count_nonzero(n) > 50
    np.testing.assert_allclose(n[n > 0], 1.0, atol=1e-6)


# -- 2D maps ------------------------------------------------------------------------
def wavy(n_strands=12, n=40, seed=4):
    rng = np.random.default_rng(seed)
    root = rng.uniform([-0.15, 1.6, -0.1], [0.15, 1.85, 0.15], size=(n_strands, 1, 3))
    s = np.linspace(0, 1, n)[None, :, None]
    drift = rng.normal(scale=0.04, size=(n_strands, 1, 3)) * [1, 0, 1] + [0, -0.25, 0]
    wave = 0.01 * np.sin(s * 20 + rng.uniform(0, 6, size=(n_strands, 1, 1)))
    return Strands.from_array(root + s * drift + wave)


def pixel_reference(strands, size, box, crossed=True):
    out = set()
    for k in range(len(strands)):
        p = strands.strand(k).astype(np.float64)
        q = box.world_to_pixel(p, size)
        for i in range(len(q) - 1):
            f = crossed_cells if crossed else sampled_cells
            out |= {(r, c) for c, r in f(q[i], q[i + 1], (size, size))}
    return out


@pytest.mark.parametrize("n", [40, 4], ids=["short-segments", "long-segments"])
def test_mask_is_the_projection_of_the_strands(n):
    s = wavy(n=n)
    size = 64
    maps = hair_maps(s, size, FULL)
    assert isinstance(maps, HairMaps)
    assert maps.orientation.shape == (2, size, size) and maps.orientation.dtype == np.float32
    assert maps.mask.shape == (size, size) and maps.mask.dtype == bool
    assert maps.depth.shape == (size, size) and maps.depth.dtype == np.float32
    np.testing.assert_array_equal(maps.mask, strand_mask(s, size, FULL))
    got = {tuple(rc) for rc in np.argwhere(maps.mask)}
    assert pixel_reference(s, size, FULL, crossed=False) <= got
    assert got == pixel_reference(s, size, FULL)


def test_hair_outside_the_box_depth_is_clipped():
    inside = np.array([[0.0, 1.7, 0.1], [0.05, 1.7, 0.1]])
    beyond = inside + [0, 0, 0.25]  # in front of the box's z_max
    assert not hair_maps(Strands.from_list([beyond]), 64).mask.any()
    across = np.array([[0.0, 1.7, 0.1], [0.05, 1.7, 0.35]])  # leaves through the front face
    m = hair_maps(Strands.from_list([across]), 64).mask
    assert 0 < m.sum() < hair_maps(Strands.from_list([inside]), 64).mask.sum()


def test_orientation_is_unit_on_the_mask_and_zero_elsewhere():
    maps = hair_maps(wavy(), 128, FULL)
    n = np.linalg.norm(maps.orientation, axis=0)
    np.testing.assert_allclose(n[maps.mask], 1.0, atol=1e-6)
    assert not np.any(maps.orientation[:, ~maps.mask]) and not np.any(maps.depth[~maps.mask])
    assert np.all((maps.depth[maps.mask] > 0) & (maps.depth[maps.mask] <= 1))
    assert not maps.mask.flags.writeable


def cross(z_horizontal, z_vertical):
    """A strand going right (+x) and one going down (-y), crossing at (0.01, 1.70)."""
    h = np.array([[-0.05, 1.7013, z_horizontal], [0.07, 1.7013, z_horizontal]])
    v = np.array([[0.0107, 1.78, z_vertical], [0.0107, 1.62, z_vertical]])
    return h, v


@pytest.mark.parametrize("front", ["horizontal", "vertical"])
def test_z_buffer_keeps_the_front_strand_in_either_order(front):
    h, v = cross(0.1, -0.05) if front == "horizontal" else cross(-0.05, 0.1)
    r, c = np.floor(FULL.world_to_pixel(np.array([0.0107, 1.7013, 0]))[::-1]).astype(int)
    want = [1, 0] if front == "horizontal" else [0, -1]
    for order in ([h, v], [v, h]):
        maps = hair_maps(Strands.from_list(order), 128, FULL)
        np.testing.assert_allclose(maps.orientation[:, r, c], want, atol=1e-6)
        assert maps.depth[r, c] == pytest.approx(FULL.normalize_depth(0.1), abs=1e-6)
        # away from the crossing each strand shows itself
        np.testing.assert_allclose(maps.orientation[:, r, c - 5], [1, 0], atol=1e-6)
        np.testing.assert_allclose(maps.orientation[:, r - 5, c], [0, -1], atol=1e-6)


def test_occluder_hides_hair_behind_it():
    h, v = cross(0.1, -0.05)
    s = Strands.from_list([h, v])
    size = 128
    occ = np.full((size, size), -np.inf)
    occ[:, size // 2 :] = 0.0  # a wall at z = 0 over the right half of the image
    maps = hair_maps(s, size, FULL, occluder_z=occ)
    free = hair_maps(s, size, FULL)
    v_only = hair_maps(Strands.from_list([v]), size, FULL).mask
    h_only = hair_maps(Strands.from_list([h]), size, FULL).mask
    hidden = v_only.copy()
    hidden[:, : size // 2] = False  # the back strand, where the wall is
    np.testing.assert_array_equal(maps.mask, free.mask & ~(hidden & ~h_only))
    assert hidden.any() and maps.mask.sum() < free.mask.sum()
    everywhere = np.full((size, size), 0.2)  # a wall in front of all hair
    assert not hair_maps(s, size, FULL, occluder_z=everywhere).mask.any()


def test_strand_counts_count_each_strand_once_per_pixel_in_front_of_the_occluder():
    h, v = cross(0.1, -0.05)
    r, c = np.floor(FULL.world_to_pixel(np.array([0.0107, 1.7013, 0]))[::-1]).astype(int)
    zigzag = np.array([[-0.05, 1.7013, 0.0], [0.07, 1.7013, 0.0], [-0.05, 1.7013, 0.0]])  # h, back again
    counts = strand_counts(Strands.from_list([h, v, zigzag]), 128, FULL)
    assert counts[r, c] == 3 and counts[r, c - 5] == 2 and counts[r - 5, c] == 1  # zigzag: once
    np.testing.assert_array_equal(counts > 0, strand_mask(Strands.from_list([h, v]), 128, FULL))
    occ = np.full((128, 128), -np.inf)
    occ[:, :] = 0.05  # a wall between the horizontal strand (z 0.1) and the others
    np.testing.assert_array_equal(
        strand_counts(Strands.from_list([h, v, zigzag]), 128, FULL, occ),
        hair_maps(Strands.from_list([h]), 128, FULL).mask,
    )


def test_segment_pointing_at_the_camera_is_skipped():
    p = np.array([[0.01, 1.7, -0.1], [0.01, 1.7, 0.1]])
    assert not hair_maps(Strands.from_list([p]), 64, FULL).mask.any()
    assert not strand_mask(Strands.from_list([p]), 64, FULL).any()
    # in a strand, the pixel is still covered by its neighbours
    q = np.array([[0.01, 1.75, 0.0], [0.01, 1.70, 0.0], [0.0101, 1.70, 0.1], [0.0101, 1.65, 0.1]])
    maps = hair_maps(Strands.from_list([q]), 64, FULL)
    r, c = np.floor(FULL.world_to_pixel(q[1], 64)[::-1]).astype(int)
    assert maps.mask[r, c]
    np.testing.assert_allclose(maps.orientation[:, r, c], [0, -1], atol=1e-6)


def test_direction_is_in_world_axes_y_up():
    p = np.array([[0.0, 1.7, 0.0], [0.03, 1.66, 0.0]])  # right and down
    maps = hair_maps(Strands.from_list([p]), 128, FULL)
    r, c = np.floor(FULL.world_to_pixel(p[0])[::-1]).astype(int)
    np.testing.assert_allclose(maps.orientation[:, r, c], [0.6, -0.8], atol=1e-6)


def test_bad_arguments():
    s = wavy(2)
    with pytest.raises(ValueError, match="size"):
        hair_maps(s, 0)
    with pytest.raises(ValueError, match="shape"):
        hair_maps(s, 64, occluder_z=np.zeros((32, 32)))
    with pytest.raises(ValueError, match="NaN"):
        hair_maps(s, 64, occluder_z=np.full((64, 64), np.nan))
    empty = hair_maps(Strands.empty(), 32)
    assert not empty.mask.any() and not empty.orientation.any()


def test_voxelize_does_not_depend_on_how_finely_a_line_is_sampled():
    from hairsketch.core.frame import FULL
    from hairsketch.core.raster import voxelize
    from hairsketch.core.strands import Strands

    a, b = np.array([-0.21, 1.31, -0.17]), np.array([0.19, 1.83, 0.2])
    coarse = Strands.from_list([np.stack([a, b])])
    fine = Strands.from_list([a + np.linspace(0, 1, 97)[:, None] * (b - a)])
    fc, ff = voxelize(coarse, FULL), voxelize(fine, FULL)
    occ = (fc**2).sum(0) > 0
    assert occ.sum() > 100
    np.testing.assert_array_equal(occ, (ff**2).sum(0) > 0)
    np.testing.assert_allclose(fc, ff, atol=1e-4)  # float32 vertices bend the fine line by ~1e-5
