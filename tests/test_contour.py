from pathlib import Path

import numpy as np
import pytest

from hairsketch.core.frame import FULL, HALF
from hairsketch.core.strands import Strands
from hairsketch.models.contour import ContourConfig, constrain, trim_to_contour

D, H, W = HALF.grid_shape


def _scene(length: float = 0.9):
    """A field of downward cells everywhere (|v| = length), a mask over the left half of
    the image, and a bust whose front surface is at the box's middle depth in the top half."""
    raw = np.zeros((3, D, H, W), np.float32)
    raw[1] = -length
    mask = np.zeros((128, 128), bool)
    mask[:, :64] = True
    ori = np.zeros((2, 128, 128), np.float32)
    ori[0] = 1.0  # the map says: to the right (+x)
    bust_z = np.full((H, W), -np.inf)
    bust_z[: H // 2] = FULL.center[2]
    return raw, mask, ori, bust_z


def _front(bust_z, beside=-np.inf):
    """Cells in front of the bust; ``beside``: the z that stands for it where there is none."""
    z = HALF.grid_to_world(np.stack([np.arange(D), np.zeros(D), np.zeros(D)], -1))[:, 2]
    return z[:, None, None] > np.where(np.isfinite(bust_z), bust_z, beside)[None]


def test_carve_empties_only_cells_that_would_show_outside_the_contour():
    raw, mask, ori, bust_z = _scene()
    out = constrain(raw, 0.5, mask, ori, bust_z, ContourConfig(steer=False)).field
    occ = (out**2).sum(0) > 0.5
    front = _front(bust_z)
    left, right = np.s_[:, :, : W // 2], np.s_[:, :, W // 2 :]
    assert occ[left].all()  # inside the mask: everything stays
    assert not (occ[right] & front[right]).any()  # outside, in front of the bust: carved
    assert occ[right][~front[right]].all() and (~front[right]).any()  # behind the bust: kept
    assert np.allclose(out[1][occ], -1.0)  # unit cells


def test_fill_lowers_the_threshold_in_front_within_the_contour():
    raw, mask, ori, bust_z = _scene(length=0.5)  # |v|^2 = 0.25, below the threshold 0.5
    front = _front(bust_z, beside=HALF.center[2])  # beside the bust: the front half of the box
    cfg = ContourConfig(fill=0.4, steer=False, fill_depth=None)
    occ = (constrain(raw, 0.5, mask, ori, bust_z, cfg).field ** 2).sum(0) > 0.5
    left = np.zeros((D, H, W), bool)
    left[:, :, : W // 2] = True
    assert (occ == (left & front)).all()
    none = constrain(raw, 0.5, mask, ori, bust_z, ContourConfig(fill=1.0, steer=False)).field
    assert not none.any()


def test_fill_mask_limits_the_fill_to_its_own_columns():
    """An Update fills only what its outline adds to the hair's silhouette (``fill_mask``); the
    carve and the steer still take the whole mask."""
    raw, mask, ori, bust_z = _scene(length=0.5)
    front = _front(bust_z, beside=HALF.center[2])
    added = np.zeros_like(mask)
    added[:, :32] = True  # the left quarter of the image
    cfg = ContourConfig(fill=0.4, steer=False, fill_depth=None)
    occ = (constrain(raw, 0.5, mask, ori, bust_z, cfg, fill_mask=added).field ** 2).sum(0) > 0.5
    quarter = np.zeros((D, H, W), bool)
    quarter[:, :, : W // 4] = True
    assert (occ == (quarter & front)).all()


def test_fill_stops_at_the_bust_profile_no_visor():
    """A face whose nose stands 2 cells out of it at one row: the fill reaches ``fill_depth``
    cells in front of the bust's front-most point of each row, never to the box's front."""
    raw, mask, ori, bust_z = _scene(length=0.5)
    nose_row = H // 4
    bust_z[nose_row, 10] = FULL.center[2] + 2 * HALF.cell
    z = HALF.grid_to_world(np.stack([np.arange(D), np.zeros(D), np.zeros(D)], -1))[:, 2]
    cfg = ContourConfig(fill=0.4, steer=False, fill_depth=3.0)
    occ = (constrain(raw, 0.5, mask, ori, bust_z, cfg).field ** 2).sum(0) > 0.5
    for row, top in (
        (0, FULL.center[2]),
        (nose_row, FULL.center[2] + 2 * HALF.cell),
        (H - 1, FULL.center[2]),
    ):
        col = occ[:, row, 0]  # a column inside the mask
        assert col.any() and z[col].max() <= top + 3 * HALF.cell + 1e-9  # within the profile
        assert z[col].max() > top + 2 * HALF.cell  # ...and out to it
        assert not occ[z > top + 3 * HALF.cell + 1e-9, row].any()
    wide = constrain(raw, 0.5, mask, ori, bust_z, ContourConfig(fill=0.4, steer=False, fill_depth=None)).field
    assert ((wide**2).sum(0) > 0.5)[-1, 0, 0]  # without the profile: to the box's front


def test_steer_gives_visible_cells_the_maps_direction_and_keeps_z():
    raw, mask, ori, bust_z = _scene()
    raw[2] = 0.54  # raw (0, -0.72, 0.54): the unit direction (0, -0.8, 0.6)
    raw[1] = -0.72
    out = constrain(raw, 0.5, mask, ori, bust_z, ContourConfig()).field
    front = _front(bust_z)
    cell = out[:, front.argmax(0)[0, 0], 0, 0]
    assert (_front(bust_z, HALF.center[2])[:, H - 1, 0] != front[:, H - 1, 0]).any()
    np.testing.assert_allclose(out[:, 0, H - 1, 0], [0.0, -0.8, 0.6], atol=1e-5)  # beside, at the back
    np.testing.assert_allclose(cell, [0.8, 0.0, 0.6], atol=1e-5)
    behind = out[:, 0, 0, 0]  # behind the bust: the network's own direction
    np.testing.assert_allclose(behind, [0.0, -0.8, 0.6], atol=1e-5)


def test_surface_steer_follows_the_slope_of_the_hairs_front_layer():
    """The hair's front layer comes one cell toward the camera every two rows (hair falling
    forward); the map says down: with ``surface`` the visible cells point down and toward the
    camera at that slope (z / |y| = 1/2), unit; without it they keep the network's z (0)."""
    raw = np.zeros((3, D, H, W), np.float32)
    d, h = np.meshgrid(np.arange(D), np.arange(H), indexing="ij")
    raw[1][(d <= 24 + h // 2)[..., None].repeat(W, 2)] = -1.0  # in front of the box middle: facing
    mask = np.ones((128, 128), bool)
    ori = np.zeros((2, 128, 128), np.float32)
    ori[1] = -1.0
    no_bust = np.full((H, W), -np.inf)
    cfg = ContourConfig(fill=1.0, fill_depth=None, surface=True)
    out = constrain(raw, 0.5, mask, ori, no_bust, cfg).field
    row, col = 20, W // 2
    top = 24 + row // 2
    v = out[:, top, row, col]
    np.testing.assert_allclose(np.linalg.norm(v), 1.0, atol=1e-5)
    assert v[1] < 0 and v[2] / -v[1] == pytest.approx(0.5, abs=0.05)
    flat = constrain(raw, 0.5, mask, ori, no_bust, ContourConfig(fill=1.0, fill_depth=None)).field
    np.testing.assert_allclose(flat[:, top, row, col], [0.0, -1.0, 0.0], atol=1e-6)


def test_trim_cuts_strands_where_they_would_show_outside_the_mask():
    mask = np.zeros((128, 128), bool)
    mask[:, :64] = True
    mask[45:56, 30:] = False  # a notch
    bust_z = np.full((128, 128), -np.inf)
    bust_z[:, 64:] = 0.0  # a bust right of the mask, its surface at z = 0

    def at(u, v, z):
        xy = FULL.pixel_to_world_xy(np.array([u, v], float) + 0.5, 128)
        return [xy[0], xy[1], z]

    crossing = [at(50, 10, 0.1), at(60, 10, 0.1), at(70, 10, 0.1), at(40, 10, 0.1)]
    behind = [at(50, 20, -0.1), at(90, 20, -0.1), at(100, 20, -0.1)]  # hidden behind the bust
    outside = [at(70, 30, 0.1), at(50, 30, 0.1)]
    # a segment between two vertices inside the mask whose middle shows outside it
    dips = [at(20, 40, 0.1), at(40, 40, 0.1), at(40, 60, 0.1), at(20, 60, 0.1)]
    s = Strands.from_list([np.array(p) for p in (crossing, behind, outside, dips)])
    out = trim_to_contour(s, mask, bust_z, FULL)
    assert len(out) == 3
    np.testing.assert_allclose(out.strand(0), np.array(crossing[:2], np.float32))
    np.testing.assert_allclose(out.strand(1), np.array(behind, np.float32))
    np.testing.assert_allclose(out.strand(2), np.array(dips[:2], np.float32))
    assert trim_to_contour(s, np.ones((128, 128), bool), bust_z, FULL).equals(s)


def test_trim_keeps_the_vertices_it_is_told_to():
    """``keep``: the first vertices of a strand rooted outside the outline stay (hair over the
    scalp just above a hand-drawn top edge), the rest is cut where it shows outside."""
    mask = np.zeros((128, 128), bool)
    mask[:, :64] = True
    bust_z = np.full((128, 128), -np.inf)

    def at(u, v, z=0.1):
        xy = FULL.pixel_to_world_xy(np.array([u, v], float) + 0.5, 128)
        return [xy[0], xy[1], z]

    rooted_outside = np.array([at(70, 10), at(72, 12), at(74, 14), at(76, 16)])
    s = Strands.from_list([rooted_outside])
    assert len(trim_to_contour(s, mask, bust_z, FULL)) == 0  # cut at its root: a bald root
    keep = np.array([True, True, False, False])
    out = trim_to_contour(s, mask, bust_z, FULL, keep=keep)
    np.testing.assert_allclose(out.strand(0), rooted_outside[:2].astype(np.float32))


def test_scalp_keep_covers_roots_under_an_outline_drawn_inside_the_hair():
    """A hand-drawn outline whose top edge runs a little inside the hair: the trim left the roots
    above it bald; ``scalp_keep`` keeps their first centimetre or so, lying on the scalp."""
    from scipy.spatial import cKDTree

    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import View
    from hairsketch.core.sketch import Sketch
    from hairsketch.pipeline import build_from_maps
    from hairsketch.strands.growth import GrowthConfig, scalp_start

    bust = Bust.default()
    sk = Sketch.load(Path(__file__).resolve().parents[1] / "samples/sketches/front_bob.json")
    sketch_map, mask = sk.rasterize(128)
    top = np.argmax(mask.any(axis=1))
    low = mask.copy()
    low[: top + 6] = False  # the outline's top edge 6 px lower, inside the hair
    growth = GrowthConfig(n_roots=3000)
    roots, _ = scalp_start(bust, growth)

    def bald(contour):
        b = build_from_maps(sketch_map, low, View(), bust, growth=growth, contour=contour)
        return int((cKDTree(b.strands.roots).query(roots)[0] > 1e-6).sum()), b.strands

    cut, _ = bald(ContourConfig(scalp_keep=0.0))
    kept, strands = bald(ContourConfig(scalp_keep=2.0))
    assert kept < 0.5 * cut
    assert (bust.sdf(strands.points) >= -1e-3).all()
    with pytest.raises(ValueError, match="scalp_keep"):
        ContourConfig(scalp_keep=-1.0)


def test_trim_beside_the_bust_keeps_the_back_layer_no_slit():
    """A gap in the outline between side hair and a neck: a strand hanging through it
    behind the box's middle plane (the back hair) is kept, one in front of it is cut."""
    mask = np.ones((128, 128), bool)
    mask[60:, 40:46] = False  # the outline's gap beside the neck
    bust_z = np.full((128, 128), -np.inf)
    bust_z[:, 46:80] = 0.0  # the neck, its surface at z = 0

    def hanging(u, z):
        xy = FULL.pixel_to_world_xy(np.array([[u + 0.5, v + 0.5] for v in range(20, 120, 4)]), 128)
        return np.column_stack([xy, np.full(len(xy), z)])

    back_z, front_z = FULL.center[2] - 0.05, FULL.center[2] + 0.05
    s = Strands.from_list([hanging(42, back_z), hanging(42, front_z), hanging(30, back_z)])
    out = trim_to_contour(s, mask, bust_z, FULL, back=False)
    assert len(out) == 3
    np.testing.assert_array_equal(out.counts, [s.counts[0], out.counts[1], s.counts[2]])
    assert out.counts[1] < s.counts[1]  # the front layer shows through the gap: cut at it
    assert out.strand(1)[:, 1].min() > FULL.pixel_to_world_xy(np.array([0.0, 60.0]), 128)[1]
    old = trim_to_contour(s, mask, bust_z, FULL)  # the earlier trim cuts the back hair too: a slit
    assert old.counts[0] < s.counts[0]


def test_trim_outer_cuts_the_back_layer_beyond_the_silhouette_but_not_in_its_gaps():
    """``outer``: the back layer still hangs through a slit between the side hair and the neck,
    but one beyond the outline's outer edge (a pixel's ring around the drawn silhouette, made by
    hair behind the middle plane) is cut there."""
    mask = np.zeros((128, 128), bool)
    mask[20:, 30:40] = True  # side hair, left of a 6 px slit
    mask[20:60, 40:90] = True  # over the head
    bust_z = np.full((128, 128), -np.inf)
    bust_z[:, 46:80] = 0.0  # the head and neck, their surface at z = 0

    def hanging(u, z):
        xy = FULL.pixel_to_world_xy(np.array([[u + 0.5, v + 0.5] for v in range(24, 120, 4)]), 128)
        return np.column_stack([xy, np.full(len(xy), z)])

    def across(v, z):  # from inside the outline out past its left edge
        xy = FULL.pixel_to_world_xy(np.array([[u + 0.5, v + 0.5] for u in range(36, 10, -2)]), 128)
        return np.column_stack([xy, np.full(len(xy), z)])

    back_z = FULL.center[2] - 0.05
    s = Strands.from_list([hanging(42, back_z), across(80, back_z)])
    kept = trim_to_contour(s, mask, bust_z, FULL, back=False)
    np.testing.assert_array_equal(kept.counts, s.counts)  # beside the bust the back layer stays
    out = trim_to_contour(s, mask, bust_z, FULL, back=False, outer=True)
    assert out.counts[0] == s.counts[0]  # in the slit: kept, no see-through slit behind
    assert out.counts[1] == 4  # beyond the outer edge: cut before its first vertex outside, u = 28
    assert (out.strand(1)[:, 0] >= FULL.pixel_to_world_xy(np.array([30.0, 0.0]), 128)[0]).all()


def test_trim_pull_moves_a_grazing_vertex_inside_and_keeps_the_rest_of_its_strand():
    """``pull``: a strand that leaves the outline by a pixel and comes back is not cut there:
    that vertex moves just inside the mask's edge (x and y only) and the strand goes on; one that
    goes farther out than ``pull`` is cut as before."""
    mask = np.zeros((128, 128), bool)
    mask[20:100, 30:90] = True
    bust_z = np.full((128, 128), -np.inf)

    def at(u, v, z=0.1):
        xy = FULL.pixel_to_world_xy(np.array([u, v], float), 128)
        return [xy[0], xy[1], z]

    grazing = np.array([at(40.5, 50.5), at(33.5, 50.5), at(29.4, 51.5), at(33.5, 53.5), at(40.5, 55.5)])
    far = np.array([at(40.5, 70.5), at(33.5, 70.5), at(25.5, 71.5), at(33.5, 73.5)])
    s = Strands.from_list([grazing, far])
    cut = trim_to_contour(s, mask, bust_z, FULL)
    np.testing.assert_array_equal(cut.counts, [2, 2])  # cut at the vertex outside (u < 30)
    out = trim_to_contour(s, mask, bust_z, FULL, pull=2.0)
    np.testing.assert_array_equal(out.counts, [5, 2])
    moved = out.strand(0)[2]
    u, v = FULL.world_to_pixel(moved[None].astype(np.float64), 128)[0]
    assert 30.0 < u < 30.1 and v == pytest.approx(51.5, abs=1e-4)  # just inside, the least move
    assert moved[2] == pytest.approx(0.1)  # depth kept
    np.testing.assert_allclose(np.delete(out.strand(0), 2, axis=0), np.delete(grazing, 2, axis=0), atol=1e-6)
    with pytest.raises(ValueError, match="pull"):
        ContourConfig(pull=-1.0)


def test_truncated_keeps_the_first_vertices_and_drops_short_strands():
    s = Strands.from_list([np.zeros((4, 3)) + i for i in range(3)])
    t = s.truncated([3, 1, 10])
    assert len(t) == 2 and list(t.counts) == [3, 4]
    assert np.all(t.strand(1) == 2)
    with pytest.raises(ValueError, match="one count per strand"):
        s.truncated([1, 2])


def test_bad_contour_settings_are_clear_errors():
    with pytest.raises(ValueError, match="fill"):
        ContourConfig(fill=0.0)
    with pytest.raises(ValueError, match="fill_depth"):
        ContourConfig(fill_depth=-1.0)
    with pytest.raises(ValueError, match="margin"):
        ContourConfig(margin=-1)
