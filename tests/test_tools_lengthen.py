"""Lengthen and shorten by scaling (hairsketch/tools/lengthen.py)."""

import numpy as np
import pytest

from hairsketch.core.bust import Bust
from hairsketch.core.strands import Strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.lengthen import SNAP, lengthen_strands


def helix(n=60, turns=3.0, radius=0.01, length=0.2, top=1.95):
    """A curl hanging in front of the face, far from the bust."""
    t = np.linspace(0.0, 1.0, n)
    a = 2 * np.pi * turns * t
    return np.stack([radius * np.cos(a), top - length * t, 0.26 + radius * np.sin(a)], axis=1)


def check_valid(out: Strands, before: Strands, bust):
    assert np.isfinite(out.points).all() and out.counts.min() >= 2
    np.testing.assert_array_equal(out.roots, before.roots)
    inner = np.ones(out.n_points, bool)
    inner[out.offsets[:-1]] = False
    assert bust.sdf(out.points[inner]).min() >= 0.0


def test_x1_5_gives_1_5_times_the_length(wavy_tenth, bust):
    out = lengthen_strands(wavy_tenth, 1.5, bust=bust)
    check_valid(out, wavy_tenth, bust)
    ratio = out.lengths / wavy_tenth.lengths
    assert np.abs(ratio - 1.5).max() <= 0.02 * 1.5  # the acceptance: within 2 %
    assert np.abs(ratio - 1.5).max() < 1e-4  # what it actually does: the exact length (float32 storage)
    # every old vertex is kept bit for bit, the new ones come after the old tip
    for i in range(0, len(wavy_tenth), 37):
        np.testing.assert_array_equal(out.strand(i)[: wavy_tenth.counts[i]], wavy_tenth.strand(i))
        assert out.counts[i] > wavy_tenth.counts[i]


def test_lengthen_then_shorten_returns_the_original(wavy_tenth, bust):
    """The stated tolerance: the same counts and bit-identical points (the cut snaps to the old tip)."""
    for f in (1.5, 2.0, 1.1):
        back = lengthen_strands(lengthen_strands(wavy_tenth, f, bust=bust), 1.0 / f, bust=bust)
        assert back.equals(wavy_tenth), f


def test_shorten_cuts_at_the_exact_arclength():
    s = Strands.from_list([[[0, 1.9, 0.3], [0, 1.8, 0.3], [0.1, 1.8, 0.3]], helix(20)])
    out = lengthen_strands(s, 0.25, bust=Bust.default())
    np.testing.assert_allclose(out.lengths, 0.25 * s.lengths, atol=2e-7)  # float32 points
    np.testing.assert_allclose(out.strand(0), [[0, 1.9, 0.3], [0, 1.85, 0.3]], atol=1e-7)
    assert out.counts[0] == 2
    # a cut that falls on a vertex ends there (no zero-length segment)
    at_vertex = lengthen_strands(s, 0.5, selection=np.array([True, False]), bust=Bust.default())
    np.testing.assert_array_equal(at_vertex.strand(0), s.strand(0)[:2])
    np.testing.assert_array_equal(at_vertex.strand(1), s.strand(1))
    assert SNAP < 1e-5


def test_shorten_interpolates_per_vertex_colours():
    s = Strands.from_list([[[0, 1.9, 0.3], [0, 1.8, 0.3], [0, 1.7, 0.3]]])
    s = s.with_colors(np.array([[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]], np.float32))
    out = lengthen_strands(s, 0.75, bust=Bust.default())
    assert out.per_vertex_colors and out.n_points == 3
    np.testing.assert_allclose(out.colors[-1], [0.75, 0.75, 0.75], atol=1e-6)
    longer = lengthen_strands(s, 2.0, bust=Bust.default())
    assert longer.per_vertex_colors and longer.n_points > 3
    np.testing.assert_array_equal(longer.colors[3:], np.ones((longer.n_points - 3, 3)))  # the tip's colour


def test_a_curl_keeps_curling_and_a_straight_strand_stays_straight():
    s = Strands.from_list([helix(), [[0.05, 1.95, 0.26], [0.05, 1.85, 0.26], [0.05, 1.75, 0.26]]])
    out = lengthen_strands(s, 1.5, bust=Bust.default())
    new = out.strand(0)[60:]
    # the extension circles about the same vertical axis with the same radius (above the shoulders)
    r = np.linalg.norm(new[:, [0, 2]] - [0.0, 0.26], axis=1)
    np.testing.assert_allclose(r, 0.01, atol=0.002)
    assert np.all(np.diff(new[:, 1]) < 0)  # and keeps going down at its pitch
    straight = out.strand(1)
    np.testing.assert_allclose(straight[:, [0, 2]], [[0.05, 0.26]] * len(straight), atol=1e-6)


def test_past_the_shoulders_an_extension_falls():
    # a strand that ends low, pointing forward and out: its extension turns to hang down
    s = Strands.from_list([[[0.25, 1.45, 0.2], [0.26, 1.44, 0.21], [0.27, 1.43, 0.22], [0.28, 1.42, 0.23]]])
    out = lengthen_strands(s, 8.0, bust=Bust.default())
    tail = np.diff(out.strand(0)[-5:].astype(np.float64), axis=0)
    tail /= np.linalg.norm(tail, axis=1, keepdims=True)
    assert (tail[:, 1] < -0.95).all()


def test_extensions_stay_outside_the_bust(bust):
    # strands on the shoulder pointing into the torso
    s = Strands.from_list([[[x, 1.55, 0.0], [x, 1.53, 0.0], [x, 1.515, 0.0]] for x in (0.12, 0.16, 0.2)])
    assert bust.sdf(s.points).min() >= 0.0
    out = lengthen_strands(s, 10.0, bust=bust)
    check_valid(out, s, bust)
    np.testing.assert_allclose(out.lengths, 10.0 * s.lengths, rtol=1e-3)


def test_selection_and_identity(wavy_tenth, bust):
    sel = np.zeros(len(wavy_tenth), bool)
    sel[::3] = True
    out = lengthen_strands(wavy_tenth, 1.3, selection=sel, bust=bust)
    np.testing.assert_array_equal(out.counts[~sel], wavy_tenth.counts[~sel])
    np.testing.assert_allclose(out.lengths[sel] / wavy_tenth.lengths[sel], 1.3, rtol=1e-4)
    assert lengthen_strands(wavy_tenth, 1.0) is wavy_tenth


@pytest.mark.parametrize(
    "factor, selection, words",
    [
        (0.0, None, "factor must be a positive"),
        (-1.5, None, "factor must be a positive"),
        (float("nan"), None, "factor must be a positive"),
        ("two", None, "factor must be a number"),
        (100.0, None, "too large"),
        (1.5, "empty", "selection is empty"),
        (1.5, "short", "one true/false per strand"),
    ],
)
def test_bad_input_is_a_tool_error(wavy_tenth, factor, selection, words):
    if selection == "empty":
        selection = np.zeros(len(wavy_tenth), bool)
    elif selection == "short":
        selection = np.ones(3, bool)
    with pytest.raises(ToolError, match=words):
        lengthen_strands(wavy_tenth, factor, selection)
    with pytest.raises(ToolError, match="no hair yet"):
        lengthen_strands(Strands.empty(), 1.5)


def test_a_cut_on_a_chord_that_dips_into_the_bust_is_pushed_out(bust):
    """(found by tests/test_tools_hypothesis.py) vertices outside, the chord between them inside."""
    from hairsketch.strands.styles.head import HEAD_CENTER, surface_point

    angles = np.radians([0.0, 20.0, 40.0])
    dirs = np.stack([np.sin(angles), np.cos(angles), np.zeros(3)], axis=1)
    surf = surface_point(bust, dirs)
    out_ = surf - HEAD_CENTER
    pts = HEAD_CENTER + out_ * (1.0 + 0.001 / np.linalg.norm(out_, axis=1))[:, None]  # 1 mm outside
    s = Strands.from_list([pts])
    assert bust.sdf(s.points).min() > 0 and bust.sdf(0.5 * (pts[1] + pts[2])) < 0
    out = lengthen_strands(s, 0.75, bust=bust)
    check_valid(out, s, bust)
    np.testing.assert_allclose(out.lengths, 0.75 * s.lengths, rtol=0.02)


def test_a_lengthen_past_the_points_limit_is_refused_before_anything_is_made(wavy_tenth, monkeypatch):
    monkeypatch.setenv("HAIRSKETCH_MAX_POINTS", str(wavy_tenth.n_points + 10))
    with pytest.raises(ToolError, match="HAIRSKETCH_MAX_POINTS"):
        lengthen_strands(wavy_tenth, 3.0)
    shorter = lengthen_strands(wavy_tenth, 0.5)  # shortening never adds a point
    assert shorter.n_points < wavy_tenth.n_points
    monkeypatch.setenv("HAIRSKETCH_MAX_POINTS", str(10 * wavy_tenth.n_points))
    assert lengthen_strands(wavy_tenth, 3.0).n_points > 2 * wavy_tenth.n_points


def _tail_directions(strand, k=5):
    d = np.diff(strand[-k - 1 :].astype(np.float64), axis=0)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_straight_hair_lengthened_above_the_chin_falls():
    # a straight strand standing out sideways at eye height, in the air in front of the face
    s = Strands.from_list([[[0.02 * i, 1.85, 0.3] for i in range(8)]])
    out = lengthen_strands(s, 6.0, bust=Bust.default())
    assert (_tail_directions(out.strand(0))[:, 1] < -0.9).all()


def test_a_kinked_tip_is_not_repeated_as_a_curl():
    # straight down, then a last segment bent 50 deg sideways (a grown strand's end at the field's
    # edge): the extension does not spiral, it goes on along the tip's course and falls
    pts = [[0.0, 1.95 - 0.01 * i, 0.3] for i in range(14)]
    pts.append([pts[-1][0] + 0.01 * np.sin(np.radians(50)), pts[-1][1] - 0.01 * np.cos(np.radians(50)), 0.3])
    out = lengthen_strands(Strands.from_list([pts]), 3.0, bust=Bust.default())
    ext = out.strand(0)[len(pts) - 1 :].astype(np.float64)
    d = np.diff(ext, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    turns = np.degrees(np.arccos(np.clip((d[1:] * d[:-1]).sum(1), -1, 1)))
    assert turns.max() < 10.0  # no repeated 50 deg bend
    assert (d[:, 1] < -0.5).all()  # it keeps going down
