import numpy as np
import pytest

from hairsketch.core.frame import View
from hairsketch.core.strands import Strands, splice


def helix(n=50, turns=2.0, radius=0.02, pitch=0.1):
    t = np.linspace(0, 1, n)
    a = 2 * np.pi * turns * t
    return np.stack([radius * np.cos(a), -pitch * t, radius * np.sin(a)], 1)


def make():
    rng = np.random.default_rng(3)
    return Strands.from_list(
        [helix(), rng.random((7, 3)), np.zeros((1, 3)), np.array([[0, 0, 0], [1, 0, 0.0]])]
    )


def test_packing_and_access():
    s = make()
    assert len(s) == 4 and s.n_points == 60
    np.testing.assert_array_equal(s.counts, [50, 7, 1, 2])
    np.testing.assert_array_equal(s.strand(3), [[0, 0, 0], [1, 0, 0]])
    np.testing.assert_array_equal(s.roots[0], s.strand(0)[0])
    np.testing.assert_array_equal(s.tips[1], s.strand(1)[-1])
    assert not s.points.flags.writeable
    with pytest.raises(ValueError):
        s.points[0, 0] = 1


def test_lengths_match_per_strand_loop():
    s = make()
    expect = [np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in s]
    np.testing.assert_allclose(s.lengths, expect, rtol=1e-6)
    # helix arc length analytic: sqrt((2 pi r turns)^2 + pitch^2)
    assert abs(s.lengths[0] - np.hypot(2 * np.pi * 0.02 * 2, 0.1)) < 2e-3


def test_tangents_are_unit_and_root_to_tip():
    s = make()
    t = s.tangents
    norms = np.linalg.norm(t, axis=1)
    np.testing.assert_allclose(norms[s.counts.cumsum()[:2] - 1], 1, atol=1e-6)
    assert norms[50 + 7] == 0  # the single-vertex strand
    np.testing.assert_allclose(t[-1], [1, 0, 0])


def test_curvature_of_a_helix():
    # curvature of a helix: r / (r^2 + c^2), c = pitch / (2 pi turns)
    s = Strands.from_list([helix(400)])
    c = 0.1 / (2 * np.pi * 2)
    k = s.curvature[5:-5]
    np.testing.assert_allclose(k, 0.02 / (0.02**2 + c**2), rtol=2e-2)
    assert s.curvature[0] == 0 and s.curvature[-1] == 0


def test_resample_keeps_ends_and_spacing():
    s = make().subset([0, 1, 3])
    r = s.resampled(20)
    assert np.all(r.counts == 20)
    np.testing.assert_allclose(r.roots, s.roots, atol=1e-6)
    np.testing.assert_allclose(r.tips, s.tips, atol=1e-6)
    seg = np.linalg.norm(np.diff(r.strand(2), axis=0), axis=1)
    np.testing.assert_allclose(seg, 1 / 19, rtol=1e-5)
    with pytest.raises(ValueError):
        s.resampled(1)


def test_subset_concatenate_and_rotation():
    s = make()
    sub = s.subset([3, 0])
    np.testing.assert_array_equal(sub.strand(0), s.strand(3))
    np.testing.assert_array_equal(sub.strand(1), s.strand(0))
    both = Strands.concatenate([sub, s])
    assert len(both) == 6 and both.n_points == sub.n_points + s.n_points
    v = View(45, 10, 0)
    back = s.rotated(v).with_points(v.unapply(s.rotated(v).points))
    np.testing.assert_allclose(back.points, s.points, atol=1e-5)
    np.testing.assert_allclose(s.rotated(v).lengths, s.lengths, rtol=1e-5)
    assert s.equals(make()) and not s.equals(sub)


def test_bad_construction_is_rejected():
    with pytest.raises(ValueError, match="offsets"):
        Strands(np.zeros((3, 3)), [0, 2])
    with pytest.raises(ValueError, match="at least one vertex"):
        Strands(np.zeros((3, 3)), [0, 0, 3])
    with pytest.raises(ValueError, match="colors"):
        Strands(np.zeros((3, 3)), [0, 3], colors=np.zeros((2, 3)))
    assert len(Strands.empty()) == 0 and Strands.empty().resampled(4).n_points == 0


def test_splice_replaces_strands_in_place_and_refuses_indices_out_of_order():
    s = Strands.from_list([np.zeros((2, 3)), np.ones((3, 3)), np.full((2, 3), 2.0)], colors=[[1, 0, 0]] * 3)
    wisp = Strands.from_list([np.full((4, 3), 7.0), np.full((5, 3), 9.0)], colors=[[0, 1, 0]] * 2)
    out = splice(s, [0, 2], wisp)
    np.testing.assert_array_equal(out.counts, [4, 3, 5])
    np.testing.assert_array_equal(out.strand(1), s.strand(1))
    assert out.strand(0)[0, 0] == 7.0 and out.strand(2)[0, 0] == 9.0
    np.testing.assert_array_equal(out.colors[:, 1], [1, 0, 1])
    with pytest.raises(ValueError, match="increasing"):
        splice(s, [2, 0], wisp)
    with pytest.raises(ValueError, match="increasing"):
        splice(s, [0], wisp)
