"""Curl strands into waves or helices (hairsketch/tools/curl.py)."""

import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.strands import Strands
from hairsketch.tools.curl import curl_strands
from hairsketch.tools.errors import ToolError


def hanging(x=0.0, z=0.3, length=0.3, n=40, top=1.95):
    """A straight strand hanging down in front of the face, far from the bust."""
    return np.stack([np.full(n, x), np.linspace(top, top - length, n), np.full(n, z)], axis=1)


def _distance_to_line(points, x, z):
    return np.hypot(points[:, 0] - x, points[:, 2] - z)


def test_a_straight_strand_becomes_a_helix_of_the_radius_and_period(bust):
    r, period = 0.008, 0.03
    s = Strands.from_list([hanging()])
    out = curl_strands(s, r, period, start=0.02, bust=bust)
    p, arc = out.points.astype(np.float64), out.arclength
    np.testing.assert_array_equal(out.roots, s.roots)
    assert out.counts[0] >= 0.3 * 12 / period  # a dozen vertices a turn
    full = np.ones(len(p), bool)
    full[:1] = False
    y_arc = 1.95 - p[:, 1]  # the axis is the old strand: its arc length is the drop in y
    past = y_arc > 0.02 + period + 1e-3  # past the start and the ramp
    np.testing.assert_allclose(_distance_to_line(p[past], 0.0, 0.3), r, rtol=1e-3)
    assert _distance_to_line(p[y_arc < 0.02], 0.0, 0.3).max() < 1e-6  # the roots' part stays
    # one turn per period of the old arc: the angle about the axis advances 2 pi per period
    ang = np.unwrap(np.arctan2(p[past, 2] - 0.3, p[past, 0]))
    turns = abs(ang[-1] - ang[0]) / (2 * np.pi)
    assert turns == pytest.approx((y_arc[past][-1] - y_arc[past][0]) / period, rel=0.02)
    # its curvature is the helix's, r / (r^2 + (period / 2 pi)^2)
    k = out.curvature[past][1:-1]
    assert np.median(k) == pytest.approx(r / (r**2 + (period / (2 * np.pi)) ** 2), rel=0.05)
    assert np.all(np.isfinite(arc))


def test_roundness_zero_is_a_planar_wave(bust):
    s = Strands.from_list([hanging()])
    out = curl_strands(s, 0.01, 0.05, roundness=0.0, bust=bust)
    p = out.points.astype(np.float64) - [0.0, 0.0, 0.3]
    off = p[:, [0, 2]]
    big = np.linalg.norm(off, axis=1) > 1e-3
    d = off[big] / np.linalg.norm(off[big], axis=1, keepdims=True)
    assert np.abs(np.abs(d @ d[0]) - 1.0).max() < 1e-3  # every offset on one line: one plane with the axis
    assert np.linalg.norm(off, axis=1).max() == pytest.approx(0.01, rel=0.02)


def test_only_the_selection_changes_in_order_and_locks_curl_together(bust):
    strands = Strands.from_list(
        [hanging(0.0), hanging(0.001), hanging(0.2), hanging(-0.2)],
        colors=[[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]],
    )
    sel = np.array([True, True, False, True])
    out = curl_strands(strands, 0.005, 0.02, sel, clump=0.012, bust=bust)
    assert len(out) == 4
    np.testing.assert_array_equal(out.strand(2), strands.strand(2))  # not selected: bit for bit
    np.testing.assert_array_equal(out.colors, strands.colors)
    assert out.counts[0] > strands.counts[0] and out.counts[2] == strands.counts[2]
    np.testing.assert_array_equal(out.roots, strands.roots)
    # strands 0 and 1 share a root cell: the same handedness and phase within the per-strand quarter radian
    a = out.strand(0)[-20:] - [0.0, 0.0, 0.3]
    b = out.strand(1)[-20:] - [0.001, 0.0, 0.3]
    ang = np.arccos(np.clip(np.sum(a[:, [0, 2]] * b[:, [0, 2]], 1) / (0.005**2), -1, 1))
    assert np.median(ang) < 1.0
    # and another seed turns them elsewhere
    other = curl_strands(strands, 0.005, 0.02, sel, clump=0.012, seed=5, bust=bust)
    assert not np.allclose(other.strand(0), out.strand(0))


def test_curled_hair_stays_out_of_the_bust_and_keeps_its_roots(wavy_tenth, bust):
    out = curl_strands(wavy_tenth, 0.01, 0.03, bust=bust)
    assert len(out) == len(wavy_tenth) and np.isfinite(out.points).all()
    np.testing.assert_array_equal(out.roots, wavy_tenth.roots)
    inner = np.ones(out.n_points, bool)
    inner[out.offsets[:-1]] = False
    assert bust.sdf(out.points[inner]).min() >= 0.0
    assert out.curvature.mean() > 2.0 * wavy_tenth.curvature.mean()


@pytest.mark.parametrize(
    "kw, what",
    [
        (dict(radius=0.2, period=0.03), "radius must be"),
        (dict(radius=0.01, period=0.0), "period"),
        (dict(radius=0.01, period=1.0), "period must be"),
        (dict(radius=0.01, period=0.03, roundness=2.0), "roundness"),
        (dict(radius="big", period=0.03), "radius"),
    ],
)
def test_bad_settings_are_one_line_errors(wavy_tenth, kw, what):
    with pytest.raises(ToolError, match=what):
        curl_strands(wavy_tenth, **kw)


def test_a_curl_past_the_points_limit_is_refused_before_anything_is_made(wavy_tenth, monkeypatch):
    monkeypatch.setenv("HAIRSKETCH_MAX_POINTS", str(wavy_tenth.n_points + 10))
    with pytest.raises(ToolError, match="HAIRSKETCH_MAX_POINTS"):
        curl_strands(wavy_tenth, 0.01, 0.03)
    monkeypatch.setenv("HAIRSKETCH_MAX_POINTS", str(50 * wavy_tenth.n_points))
    assert len(curl_strands(wavy_tenth, 0.01, 0.03)) == len(wavy_tenth)


def test_curl_from_the_command_line_records_an_undoable_operation(tmp_path, capsys):
    out = tmp_path / "curled.hairsession"
    src = "samples/sessions/single_view.hairsession"
    assert main(["edit", src, "curl", "--curl-radius", "6", "--curl-period", "25", "-o", str(out)]) == 0
    assert "the last a curl" in capsys.readouterr().out
    assert main(["replay", str(out), "--check"]) == 0
    assert "curl     ok" in capsys.readouterr().out
    assert main(["edit", src, "curl", "--curl-radius", "600", "--curl-period", "25", "-o", str(out)]) != 0
    err = capsys.readouterr().err
    assert "radius must be" in err and "Traceback" not in err
