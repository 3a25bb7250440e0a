"""tools/cut.py and tools/trim.py: exact scissor cuts and mask trims on hand-made strands."""

import numpy as np
import pytest

from hairsketch.core.frame import FULL, View
from hairsketch.core.strands import Strands
from hairsketch.tools.cut import apply_cut, cut_strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import project_points, unproject

SIZE = (512, 512)


def _brute_first_cut(poly2d, stroke):
    """(segment, t) of the first crossing from the root by a scalar 2 x 2 solve per pair, or None."""
    for k in range(len(poly2d) - 1):
        p, r = poly2d[k], poly2d[k + 1] - poly2d[k]
        best = None
        for j in range(len(stroke) - 1):
            q, s = stroke[j], stroke[j + 1] - stroke[j]
            m = np.array([[r[0], -s[0]], [r[1], -s[1]]])
            if abs(np.linalg.det(m)) < 1e-12:
                continue
            t, u = np.linalg.solve(m, q - p)
            if -1e-12 <= t <= 1 + 1e-12 and -1e-12 <= u <= 1 + 1e-12:
                best = t if best is None else min(best, t)
        if best is not None:
            return k, float(np.clip(best, 0, 1))
    return None


def _random_hair(rng, view, n=40, m=12):
    """Wiggly strands hanging down in the view's image, lifted to 3D at random depths."""
    polys = []
    for _ in range(n):
        start = rng.uniform([100, 60], [400, 200])
        steps = rng.normal([0, 25], [12, 6], size=(m - 1, 2))
        xy = np.vstack([start, start + np.cumsum(steps, axis=0)])
        depth = FULL.center[2] + rng.uniform(-0.1, 0.1) + rng.normal(0, 0.003, m).cumsum()
        polys.append(unproject(xy, depth, view, SIZE))
    return Strands.from_list(polys)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("view", [View(), View(40, -15)])
def test_cut_matches_brute_force(seed, view):
    rng = np.random.default_rng(seed)
    hair = _random_hair(rng, view)
    stroke = np.array([[60, 260], [250, 330], [460, 250]]) + rng.normal(0, 20, (3, 2))
    res = cut_strands(hair, stroke, view, SIZE)
    xy_all, _ = project_points(hair.points, view, SIZE)
    out = iter(range(len(res.strands)))
    n_cut = 0
    for i in range(len(hair)):
        orig = hair.strand(i).astype(np.float64)
        xy = xy_all[hair.offsets[i] : hair.offsets[i + 1]]
        hit = _brute_first_cut(xy, stroke)
        if hit is None:
            np.testing.assert_array_equal(res.strands.strand(next(out)), hair.strand(i))
            continue
        n_cut += 1
        k, t = hit
        expect = np.vstack([orig[: k + 1], orig[k] + t * (orig[k + 1] - orig[k])]) if t > 0 else orig[: k + 1]
        if len(expect) < 2:
            continue  # removed
        got = res.strands.strand(next(out))
        assert len(got) == len(expect)
        np.testing.assert_array_equal(got[:-1], hair.strand(i)[: len(expect) - 1])  # roots never move
        np.testing.assert_allclose(got[-1], expect[-1], atol=1e-6)
        # the new end lies on the stroke in the image
        end_xy, _ = project_points(got[-1:], view, SIZE)
        d = min(_point_segment(end_xy[0], a, b) for a, b in zip(stroke[:-1], stroke[1:], strict=True))
        assert d < 1e-3
    assert next(out, None) is None
    assert res.n_cut == n_cut > 5
    assert res.n_removed == len(hair) - len(res.strands)


def _point_segment(p, a, b):
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def test_first_crossing_from_the_root_and_rest_dropped():
    """A strand zig-zagging across the stroke three times is cut at the first crossing."""
    view = View()
    xy = np.array([[100, 100], [100, 200], [120, 100], [140, 200], [160, 100.0]])
    hair = Strands.from_list([unproject(xy, np.full(5, 0.05), view, SIZE)])
    res = cut_strands(hair, [[50, 150], [300, 150]], view, SIZE)
    got, _ = project_points(res.strands.strand(0), view, SIZE)
    np.testing.assert_allclose(got, [[100, 100], [100, 150]], atol=1e-4)
    assert res.n_cut == 1 and res.n_removed == 0


def test_stroke_over_the_root_removes_the_strand():
    view = View()
    xy = np.array([[100, 100], [100, 200.0]])
    hair = Strands.from_list([unproject(xy, np.full(2, 0.05), view, SIZE)] * 2)
    res = cut_strands(hair, [[50, 100], [300, 100]], view, SIZE)
    assert len(res.strands) == 0 and res.n_removed == 2


def test_front_only_keeps_hidden_strands():
    """Two strands on the same pixels, one behind the other: front_only cuts only the front one."""
    view = View()
    xy = np.stack([np.full(30, 40.0), np.linspace(420, 500, 30)], axis=1)  # beside the bust, below the chin
    front = unproject(xy, np.full(30, 0.1), view, SIZE)
    back = unproject(xy + [0.3, 0], np.full(30, 0.0), view, SIZE)
    hair = Strands.from_list([front, back])
    stroke = [[20, 460], [60, 460]]
    both = cut_strands(hair, stroke, view, SIZE)
    assert both.n_cut == 2
    res = cut_strands(hair, stroke, view, SIZE, front_only=True)
    assert res.n_cut == 1
    assert len(res.strands.strand(0)) < 30 and res.strands.strand(1).shape == (30, 3)
    np.testing.assert_array_equal(res.strands.strand(1), hair.strand(1))


def test_front_only_keeps_strands_behind_the_bust():
    """A strand behind the head in the front view is hidden by the bust."""
    view = View()
    c = FULL.world_to_pixel(np.array([0.0, 1.6, 0.0]), 512)  # the middle of the face
    xy = np.stack([np.full(20, c[0]), np.linspace(c[1] - 40, c[1] + 40, 20)], axis=1)
    behind = unproject(xy, np.full(20, FULL.lo[2] + 0.01), view, SIZE)
    hair = Strands.from_list([behind])
    stroke = [[c[0] - 20, c[1]], [c[0] + 20, c[1]]]
    assert cut_strands(hair, stroke, view, SIZE).n_cut == 1
    with pytest.raises(ToolError, match="front layer"):
        cut_strands(hair, stroke, view, SIZE, front_only=True)


def test_apply_cut_replays_exactly():
    rng = np.random.default_rng(3)
    hair = _random_hair(rng, View())
    res = cut_strands(hair, [[50, 300], [450, 300]], View(), SIZE)
    assert apply_cut(hair, res.keep, res.cut_index, res.cut_t).equals(res.strands)


@pytest.mark.parametrize(
    "stroke, match",
    [
        ([[0, 0]], "at least 2"),
        ([[0, 0], [np.nan, 1]], "finite"),
        ([[1, 2, 3]], "shape"),
        ("ab", "list"),
        ([[0.0, 0.0], [0.0, 5.6e-307]], "no length"),  # found by the hypothesis test (an overflow)
    ],
)
def test_bad_strokes(stroke, match):
    hair = _random_hair(np.random.default_rng(0), View())
    with pytest.raises(ToolError, match=match):
        cut_strands(hair, stroke, View(), SIZE)


def test_stroke_crossing_nothing():
    hair = _random_hair(np.random.default_rng(0), View())
    with pytest.raises(ToolError, match="crosses no strand"):
        cut_strands(hair, [[0, 5], [30, 5]], View(), SIZE)


# -- trim -------------------------------------------------------------------------
def _disc(size, centre, radius):
    h, w = size[1], size[0]
    r, c = np.mgrid[0:h, 0:w] + 0.5
    return np.hypot(c - centre[0], r - centre[1]) < radius


@pytest.mark.parametrize("view", [View(), View(-60, 10)])
def test_trim_leaves_no_vertex_outside_the_new_mask(view):
    from hairsketch.tools.trim import trim_strands

    rng = np.random.default_rng(5)
    hair = _random_hair(rng, view, n=60, m=20)
    mask = _disc(SIZE, (250, 250), 170) & ~_disc(SIZE, (330, 330), 60)
    res = trim_strands(hair, mask, view)
    xy, _ = project_points(res.strands.points, view, SIZE)
    c = np.floor(xy).astype(int)
    assert np.all((c >= 0) & (c < 512))
    assert mask[c[:, 1], c[:, 0]].all()  # no vertex outside
    assert res.n_cut > 10 and res.n_removed < res.n_cut
    # each cut strand ends within a thousandth of a pixel of the mask edge, on its old segment
    for i, t in zip(res.cut_index, res.cut_t, strict=True):
        a = hair.offsets[i] + res.keep[i] - 1
        p = hair.points[a] + t * (hair.points[a + 1].astype(np.float64) - hair.points[a])
        q = hair.points[a] + min(1.0, t + 3e-3 / np.linalg.norm(np.diff(xy_of(hair, a, view), axis=0))) * (
            hair.points[a + 1].astype(np.float64) - hair.points[a]
        )
        pq = np.floor(project_points(np.stack([p, q]), view, SIZE)[0]).astype(int)
        inside = [bool(mask[r, c]) for c, r in pq]
        assert inside == [True, False]
    # vertices before the first outside one are kept bit-identical; strands never outside are unchanged
    assert apply_cut(hair, res.keep, res.cut_index, res.cut_t).equals(res.strands)


def xy_of(hair, a, view):
    return project_points(hair.points[a : a + 2], view, SIZE)[0]


def test_trim_grown_mask_needs_an_update():
    from hairsketch.tools.trim import check_mask_change

    old = _disc(SIZE, (250, 250), 100)
    check_mask_change(old, old & ~_disc(SIZE, (250, 330), 30))  # smaller: fine
    with pytest.raises(ToolError, match=r"needs an Update \(V2VNet\)"):
        check_mask_change(old, _disc(SIZE, (250, 250), 101))


def test_trim_by_lasso_removes_hair_in_the_lasso_only():
    from hairsketch.tools.trim import hair_silhouette, trim_by_lasso

    view = View()
    hair = _random_hair(np.random.default_rng(6), view, n=50, m=20)
    lasso = [[0, 330], [512, 330], [512, 512], [0, 512]]
    res = trim_by_lasso(hair, lasso, view, SIZE)
    xy, _ = project_points(res.strands.points, view, SIZE)
    assert xy[:, 1].max() < 330 + 0.5  # pixel centres below 330.5 are in the lasso
    sil = hair_silhouette(hair, view, SIZE)
    new_sil = hair_silhouette(res.strands, view, SIZE)
    assert not (new_sil & ~sil).any()
    with pytest.raises(ToolError, match="needs an Update"):
        trim_by_lasso(hair, [[0, 0], [512, 0], [512, 40], [0, 40]], view, SIZE, mode="add")
    with pytest.raises(ToolError, match="removes no hair"):
        trim_by_lasso(hair, [[0, 0], [50, 0], [50, 20]], view, SIZE)
