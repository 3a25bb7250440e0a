"""What an Update regrows keeps the hair's colours and widths (strands.carry_looks)."""

import numpy as np

from hairsketch.core.strands import Strands, carry_looks


def comb(roots_x, n=5, length=0.2, dx=0.0):
    """Straight strands hanging from roots at x = roots_x (y = 1.9, z = 0)."""
    t = np.linspace(0.0, 1.0, n)
    return Strands.from_list(
        [np.stack([np.full(n, x + dx), 1.9 - length * t, np.zeros(n)], 1) for x in roots_x]
    )


def test_each_grown_strand_takes_the_colour_and_width_of_the_nearest_old_root():
    before = comb([0.0, 0.1, 0.2])
    colors = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    before = Strands(before.points, before.offsets, colors, np.array([1e-4, 2e-4, 3e-4], np.float32))
    grown = comb([0.19, 0.01, 0.12, 0.09], n=9, length=0.35)
    out = carry_looks(grown, before)
    np.testing.assert_array_equal(out.points, grown.points)
    np.testing.assert_array_equal(out.colors, colors[[2, 0, 1, 1]])
    np.testing.assert_allclose(out.widths, [3e-4, 1e-4, 2e-4, 2e-4])


def test_a_gradient_is_read_at_the_same_fraction_of_the_length():
    before = comb([0.0, 0.1], n=3)  # root, middle, tip
    grad = np.array([[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1], [1, 0, 0], [1, 0, 0], [1, 0, 0]], np.float32)
    before = before.with_colors(grad)
    grown = comb([0.01, 0.11], n=5, length=0.5)  # longer, more vertices: fractions 0, 1/4, ..., 1
    out = carry_looks(grown, before)
    assert out.per_vertex_colors
    np.testing.assert_allclose(out.colors[:5, 0], [0.0, 0.25, 0.5, 0.75, 1.0], atol=1e-6)
    np.testing.assert_allclose(out.colors[5:], np.repeat([[1, 0, 0]], 5, 0))


def test_nothing_to_carry_from_or_to():
    grown = comb([0.0])
    assert carry_looks(grown, Strands.empty()) is grown
    assert len(carry_looks(Strands.empty(), grown)) == 0
