"""Laplacian deform of a selected wisp (hairsketch/tools/deform.py)."""

import numpy as np
import pytest

from hairsketch.core.frame import View
from hairsketch.core.strands import Strands
from hairsketch.strands.io import load_strands
from hairsketch.tools import deform as deform_mod
from hairsketch.tools.deform import WispDeform, deform_wisp, falloff, uniform_laplacian
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import project_points, unproject

SIZE = (512, 512)
#: The stated bound: per-segment length change for drags that do not force a stretch (see deform.py).
SEGMENT_BOUND = 0.02
#: ... and for drags that do: the root-to-handle length exceeds the forced stretch by at most this.
FORCED_EXCESS = 0.025


def wavy_wisp(n=40, k=60, x0=-0.06, amp=0.006):
    """Wavy strands hanging in front of the face (outside the bust), roots at the top."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, k)
    lines = []
    for i in range(n):
        x = x0 + 0.12 * i / (n - 1)
        z = 0.24 + 0.01 * rng.random()
        y = 1.92 - 0.35 * t
        lines.append(np.stack([x + amp * np.sin(18 * t + i), y, z + amp * np.cos(18 * t + i)], axis=1))
    return Strands.from_list(lines)


def seg_change(a: Strands, b: Strands) -> np.ndarray:
    m = a.segment_mask
    return np.abs(b.segment_lengths[m] / a.segment_lengths[m] - 1.0)


def mid_handle(s, i=20):
    xy, _ = project_points(s.points, View(), SIZE)
    return xy[s.offsets[i] + s.counts[i] // 2]


def test_handles_roots_lengths_and_unselected(bust):
    s = wavy_wisp()
    sel = np.zeros(len(s), bool)
    sel[10:30] = True
    h = mid_handle(s)
    target = h + np.array([12.0, -4.0])
    out = deform_wisp(s, sel, View(), SIZE, h, target, 25.0, bust=bust)
    assert out.offsets is s.offsets or np.array_equal(out.offsets, s.offsets)
    assert np.isfinite(out.points).all()
    np.testing.assert_array_equal(out.roots, s.roots)  # bit for bit
    # handle vertices, found independently: within the radius in projection, not roots
    xy, _ = project_points(s.points, View(), SIZE)
    dist = np.linalg.norm(xy - h, axis=1)
    root = np.zeros(s.n_points, bool)
    root[s.offsets[:-1]] = True
    near = (dist <= 25.0) & ~root & sel[s.strand_index]
    d_min = np.full(len(s), np.inf)
    np.minimum.at(d_min, s.strand_index[near], dist[near])
    w = falloff(d_min / 25.0)
    e = unproject(np.stack([h, target]), np.zeros(2), View(), SIZE)
    e = e[1] - e[0]
    expect = s.points[near].astype(np.float64) + w[s.strand_index[near], None] * e
    np.testing.assert_allclose(out.points[near], expect, atol=2e-7)
    assert near.sum() > 20 and (w[sel] > 0.9).any()
    # unselected strands (and selected ones out of reach) are bit-identical
    still = ~(w > 0)
    rows = still[s.strand_index]
    np.testing.assert_array_equal(out.points[rows], s.points[rows])
    assert not still[sel].all() and still[~sel].all()
    # lengths: the drag leaves slack in the wavy strands, so the stated bound holds
    assert seg_change(s, out).max() <= SEGMENT_BOUND
    assert np.abs(out.lengths / s.lengths - 1).max() <= 0.01


@pytest.mark.parametrize("drag", [[15.0, 0.0], [0.0, -10.0], [-10.0, -10.0]])
def test_length_bound_when_the_drag_leaves_slack(drag, bust):
    s = wavy_wisp()
    h = mid_handle(s)
    out = deform_wisp(s, np.ones(len(s), bool), View(), SIZE, h, h + drag, 25.0, bust=bust)
    assert seg_change(s, out).max() <= SEGMENT_BOUND


def test_a_pull_past_the_slack_stretches_only_as_forced(bust):
    """Pulled along the strand beyond its slack, the root-to-handle part must stretch (handles are exact)."""
    s = wavy_wisp()
    h = mid_handle(s)
    wd = WispDeform(s, np.ones(len(s), bool), View(), SIZE, h, 25.0, bust=bust)
    out = wd.solve(h + [0.0, 20.0])
    part_in, part_out = s.subset(wd.moved), out.subset(wd.moved)
    first_handle = np.array([np.flatnonzero(f)[1] for f in np.split(wd._fixed, part_in.offsets[1:-1])])
    at = part_in.offsets[:-1] + first_handle
    chord = np.linalg.norm(part_out.points[at] - part_out.roots, axis=1)
    arc = part_in.arclength[at]
    forced = np.maximum(chord / arc - 1.0, 0.0)
    assert forced.max() > 0.02  # this drag does force a stretch
    got = part_out.arclength[at] / arc - 1.0
    assert (got - forced).max() <= FORCED_EXCESS  # the stated bound: at most 2.5 % more than forced


def test_solve_reuses_the_factorization_and_matches_one_shot(bust):
    s = wavy_wisp()
    sel = np.ones(len(s), bool)
    h = mid_handle(s)
    wd = WispDeform(s, sel, View(), SIZE, h, 30.0, bust=bust)
    a = wd.solve(h + [10.0, 0.0])
    wd.solve(h + [-25.0, 15.0])  # no state kept between updates
    b = wd.solve(h + [10.0, 0.0])
    assert a.equals(b)
    assert a.equals(deform_wisp(s, sel, View(), SIZE, h, h + [10.0, 0.0], 30.0, bust=bust))
    assert wd.solve(h).equals(s)  # no drag: the hair as it was


def test_laplacian_step_is_the_least_squares_solution(monkeypatch, bust):
    """Without length passes, the free vertices solve min |L x - delta|^2 under the constraints."""
    monkeypatch.setattr(deform_mod, "LENGTH_PASSES", 0)
    s = wavy_wisp(n=3, k=12)
    sel = np.ones(len(s), bool)
    h = mid_handle(s, 1)
    wd = WispDeform(s, sel, View(), SIZE, h, 12.0, bust=bust)
    out = wd.solve(h + [6.0, -4.0])
    part = s.subset(wd.moved)
    lap = uniform_laplacian(part.offsets).toarray()
    p0 = part.points.astype(np.float64)
    fixed = wd._fixed
    x = part.points.astype(np.float64).copy()
    rows = np.concatenate([np.arange(s.offsets[i], s.offsets[i + 1]) for i in wd.moved])
    x[fixed] = out.points[rows][fixed]
    rhs = lap @ p0 - lap[:, fixed] @ x[fixed]
    sol, *_ = np.linalg.lstsq(lap[:, ~fixed], rhs, rcond=None)
    np.testing.assert_allclose(out.points[rows][~fixed], sol, atol=2e-6)


def test_smooth_falloff_across_the_wisp_and_no_kink(bust):
    s = wavy_wisp()
    sel = np.ones(len(s), bool)
    h = mid_handle(s)
    out = deform_wisp(s, sel, View(), SIZE, h, h + [20.0, 0.0], 40.0, bust=bust)
    move = np.linalg.norm(out.points - s.points, axis=1)
    per = np.zeros(len(s))
    np.maximum.at(per, s.strand_index, move)
    # the strand under the handle moves the most; the move falls off smoothly to the wisp's sides
    assert per.argmax() in (19, 20, 21)
    steps = np.abs(np.diff(per))
    assert steps.max() < 0.25 * per.max()  # a hard-edged grab would jump by the whole drag
    # the strands at the edge of the grab barely move: no step where the moved part meets the rest
    xy, _ = project_points(s.points, View(), SIZE)
    d_min = np.full(len(s), np.inf)
    np.minimum.at(d_min, s.strand_index, np.linalg.norm(xy - h, axis=1))
    edge = (d_min > 0.85 * 40.0) & (d_min <= 40.0)
    assert edge.any() and per[edge].max() < 0.1 * per.max()
    # along each strand: no vertex turns much more than before (no kink at a handle's edge)
    assert turn_increase(s, out).max() < 12.0


def turn_increase(a: Strands, b: Strands) -> np.ndarray:
    def turn(st):
        p = st.points.astype(np.float64)
        u, v = p[1:-1] - p[:-2], p[2:] - p[1:-1]
        ok = st.segment_mask[:-1] & st.segment_mask[1:]
        norms = np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1)
        c = np.einsum("ij,ij->i", u, v) / np.maximum(norms, 1e-20)
        return np.degrees(np.arccos(np.clip(c, -1, 1))) * ok

    return turn(b) - turn(a)


@pytest.fixture(scope="module")
def sample():
    s = load_strands("samples/hair/wavy.data")
    return s.subset(np.arange(0, len(s), 8))


def test_sample_drag_into_the_shoulder_stays_outside_the_bust(sample, bust):
    s = sample
    r = s.roots
    d = np.linalg.norm(r - r[np.argmax(r[:, 2])], axis=1)
    sel = np.zeros(len(s), bool)
    sel[np.argsort(d)[:120]] = True
    i0 = int(np.argsort(d)[0])
    xy, _ = project_points(s.points, View(), SIZE)
    h = xy[s.offsets[i0] + s.counts[i0] // 2]
    for drag in ([0.0, 30.0], [20.0, 0.0], [0.0, -30.0]):
        out = deform_wisp(s, sel, View(), SIZE, h, h + drag, 30.0, bust=bust)
        assert np.isfinite(out.points).all() and out.counts.min() >= 2
        np.testing.assert_array_equal(out.roots, s.roots)
        inner = np.ones(out.n_points, bool)
        inner[out.offsets[:-1]] = False
        assert bust.sdf(out.points[inner]).min() >= 0.0
        rows = ~sel[s.strand_index]
        np.testing.assert_array_equal(out.points[rows], s.points[rows])


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"selection": "empty"}, "selection is empty"),
        ({"selection": None}, "nothing is selected"),
        ({"radius": 0.0}, "radius must be a positive"),
        ({"radius": float("nan")}, "radius must be a positive"),
        ({"handle": [np.nan, 3.0]}, "handle must be a finite"),
        ({"handle": [1.0, 1.0]}, "no selected strand passes within"),
        ({"image_size": (0, 5)}, "image_size"),
        ({"target": [1.0]}, "target must be a finite"),
    ],
)
def test_bad_input_is_a_tool_error(kwargs, words, bust):
    s = wavy_wisp(n=5, k=10)
    args = {
        "selection": np.ones(len(s), bool),
        "handle": mid_handle(s, 2),
        "radius": 20.0,
        "image_size": SIZE,
        "target": [100.0, 100.0],
    }
    args.update(kwargs)
    if isinstance(args["selection"], str):
        args["selection"] = np.zeros(len(s), bool)
    with pytest.raises(ToolError, match=words):
        deform_wisp(s, args["selection"], View(), args["image_size"], args["handle"], args["target"],
                    args["radius"], bust=bust)  # fmt: skip
    with pytest.raises(ToolError, match="no hair yet"):
        deform_wisp(Strands.empty(), None, View(), SIZE, [0, 0], [1, 1], 5.0)
