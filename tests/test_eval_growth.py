import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.frame import HALF
from hairsketch.core.strands import Strands
from hairsketch.eval.growth import (
    HELD_OUT_SEED,
    THRESHOLDS,
    held_out_styles,
    resample_spacing,
    score_growth,
)

C = HALF.cell


def wavy(n=40, shift=(0.0, 0.0, 0.0)):
    """n wavy strands falling through the HALF box, 6 cells apart (S, 50, 3)."""
    s = np.linspace(0.0, 0.4, 50)
    x0 = (np.arange(n) % 8 - 3.5) * 6 * C
    z0 = (np.arange(n) // 8 - 2.0) * 6 * C
    pts = np.stack(
        [x0[:, None] + 0.02 * np.sin(s / 0.05)[None], 1.85 - s[None].repeat(n, 0), z0[:, None].repeat(50, 1)],
        -1,
    )
    return Strands.from_array(pts + np.asarray(shift))


def test_resample_spacing_keeps_the_curve():
    s = wavy(5)
    r = resample_spacing(s, 0.5 * C)
    seg = np.linalg.norm(np.diff(r.points, axis=0), axis=1)[r.segment_mask]
    assert seg.max() <= 0.5 * C * 1.001
    np.testing.assert_allclose(r.roots, s.roots, atol=1e-6)
    np.testing.assert_allclose(r.tips, s.tips, atol=1e-6)
    np.testing.assert_allclose(r.lengths, s.lengths, rtol=2e-3)
    one = Strands.from_list([np.zeros((1, 3)), np.ones((3, 3)) * [0, 1.5, 0] + np.arange(3)[:, None] * C])
    assert len(resample_spacing(one, C)) == 1  # the single vertex is dropped


def test_scores_of_the_truth_are_perfect():
    t = wavy()
    s = score_growth(t, t, HALF)
    for key in ("coverage", "iou", "length_ratio", "full_length"):
        assert s[key] == pytest.approx(1.0)
    assert s["angle"] < 0.1
    for r, a in THRESHOLDS:
        assert s[f"f1@{r:g}c{a:g}"] == pytest.approx(1.0)
    assert s["curvature"] == pytest.approx(s["curvature_true"])


def test_scores_see_shifts_reversals_and_shortfalls():
    t = wavy()
    shifted = score_growth(t, wavy(shift=(1.6 * C, 0.0, 0.0)), HALF)
    assert shifted["precision@1c20"] < 0.1 and shifted["precision@2c30"] > 0.9
    assert shifted["f1@3c40"] > 0.9 and shifted["coverage"] < 0.8
    reversed_ = Strands.from_list([p[::-1] for p in t])
    r = score_growth(t, reversed_, HALF)
    assert r["coverage"] == pytest.approx(1.0) and r["angle"] > 179.0
    assert r["f1@3c40"] == 0.0  # same points, wrong root-to-tip sense
    half = Strands.from_list([p[:25] for p in t])
    h = score_growth(t, half, HALF)
    assert h["length_ratio"] == pytest.approx(0.49, abs=0.02) and h["full_length"] == 0.0
    assert h["precision@1c20"] > 0.99 and h["recall@1c20"] < 0.6
    empty = score_growth(t, Strands.empty(), HALF)
    assert empty["coverage"] == 0.0 and empty["f1@2c30"] == 0.0


def test_held_out_styles_are_beyond_training_seeds():
    a = held_out_styles(20, seed=0)
    assert a == held_out_styles(20, seed=0) and len(a) == 20
    assert all(s >= HELD_OUT_SEED >= 2**32 for _, s in a)
    assert len({f for f, _ in a}) >= 15  # every family is in
    assert not {s for _, s in a} & {s for _, s in held_out_styles(20, seed=1)}


def test_eval_growth_command_prints_the_table(capsys):
    argv = ["eval", "growth", "--styles", "1", "--strands", "300", "--vertices", "30", "--scale", "half"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "| metric | ours | simple grower | target |" in out
    row = next(line for line in out.splitlines() if line.startswith("| coverage"))
    ours, simple = (float(x) for x in row.split("|")[2:4])
    assert 0.0 < ours <= 1.0 and 0.0 <= simple <= 1.0
    assert main(["eval", "growth", "--styles", "0"]) == 2
