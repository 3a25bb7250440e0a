"""tools/select.py: wisp selection on the scalp and by a strand sketch, and combining selections."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, View
from hairsketch.core.strands import Strands
from hairsketch.strands.io import load_strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import project_points
from hairsketch.tools.select import combine_selection, paint_mask, select_by_stroke, select_on_scalp

SIZE = (512, 512)
WAVY = Path(__file__).resolve().parents[1] / "samples" / "hair" / "wavy.data"


@pytest.fixture(scope="module")
def hair():
    return load_strands(WAVY)


@pytest.mark.parametrize("view", [View(), View(90), View(180, 20)])
def test_scalp_selection_is_the_roots_in_the_region_facing_the_camera(hair, view):
    region = np.zeros(SIZE[::-1], dtype=bool)
    region[40:200, 150:380] = True
    sel = select_on_scalp(hair, region, view)
    # expected, from the bust's vertex normals (not the distance field the tool uses)
    bust = Bust.default()
    roots = hair.roots.astype(np.float64)
    px = FULL.world_to_pixel(view.apply(roots), 512)
    c = np.floor(px).astype(int)
    on_image = np.all((c >= 0) & (c < 512), axis=1)
    in_region = region[np.clip(c[:, 1], 0, 511), np.clip(c[:, 0], 0, 511)] & on_image
    normal = bust.vertex_normals[cKDTree(bust.vertices).query(roots)[1]]
    nz = view.apply_dirs(normal)[:, 2]
    clear = np.abs(nz) > 0.1  # away from the grazing rim, where the two normals may disagree
    expected = in_region & (nz > 0)
    assert clear[in_region].mean() > 0.6
    np.testing.assert_array_equal(sel[clear], expected[clear])
    assert sel.sum() > 50
    assert not (sel & ~in_region).any()


def test_front_and_back_select_different_roots(hair):
    region = np.ones(SIZE[::-1], dtype=bool)
    front = select_on_scalp(hair, region, View())
    back = select_on_scalp(hair, region, View(180))
    assert not (front & back).any()
    assert (front | back).mean() > 0.8


def test_paint_mask():
    m = paint_mask([[[100, 100], [200, 100]], [[300, 300]]], 10, SIZE)
    assert m[100, 150] and m[109, 150] and not m[112, 150]
    assert m[300, 300] and not m[300, 312]
    with pytest.raises(ToolError, match="radius"):
        paint_mask([[[1, 1]]], 0, SIZE)


def _traced(hair, i, view):
    return project_points(hair.strand(i), view, SIZE)[0]


@pytest.mark.parametrize("seed", range(4))
def test_strand_sketch_selects_the_strand_and_its_wisp_not_the_other_side(hair, seed):
    view = View()
    roots = hair.roots.astype(np.float64)
    rng = np.random.default_rng(seed)
    i = int(rng.choice(np.flatnonzero(np.abs(roots[:, 0]) > 0.04)))  # a strand off the parting
    sel = select_by_stroke(hair, _traced(hair, i, view), view, SIZE)
    assert sel[i]
    assert sel.sum() >= 10  # a wisp, not one strand
    spread = np.linalg.norm(roots[sel] - roots[i], axis=1)
    assert spread.max() < 0.12  # its neighbours, not scattered strands
    mirror = cKDTree(roots).query(roots[i] * [-1, 1, 1])[1]
    assert not sel[mirror]
    other_side = (np.sign(roots[sel, 0]) != np.sign(roots[i, 0])) & (np.abs(roots[sel, 0]) > 0.03)
    assert not other_side.any()


def test_strand_sketch_without_growth_is_the_matches_only(hair):
    view = View(90)
    i = 123
    stroke = _traced(hair, i, view)
    small = select_by_stroke(hair, stroke, view, SIZE, grow=0.0)
    big = select_by_stroke(hair, stroke, view, SIZE)
    assert small[i] and not (small & ~big).any() and big.sum() > small.sum()


def test_strand_sketch_errors(hair):
    with pytest.raises(ToolError, match="matches no strand"):
        select_by_stroke(hair, [[0, 0], [10, 500]], View(), SIZE)
    with pytest.raises(ToolError, match="no hair yet"):
        select_by_stroke(Strands.empty(), [[0, 0], [10, 500]], View(), SIZE)
    with pytest.raises(ToolError, match="threshold"):
        select_by_stroke(hair, [[0, 0], [10, 500]], View(), SIZE, threshold=-1)


def test_combine_selection():
    a = np.array([1, 1, 0, 0], bool)
    b = np.array([0, 1, 1, 0], bool)
    np.testing.assert_array_equal(combine_selection(a, b, "replace"), b)
    np.testing.assert_array_equal(combine_selection(a, b, "add"), [1, 1, 1, 0])
    np.testing.assert_array_equal(combine_selection(a, b, "subtract"), [1, 0, 0, 0])
    np.testing.assert_array_equal(combine_selection(a, None, "invert"), [0, 0, 1, 1])
    np.testing.assert_array_equal(combine_selection(a, None, "clear"), [0, 0, 0, 0])
    np.testing.assert_array_equal(combine_selection(None, b, "add"), b)
    with pytest.raises(ToolError, match="mode"):
        combine_selection(a, b, "xor")
    with pytest.raises(ToolError, match="different hair"):
        combine_selection(a, b[:3], "add")
