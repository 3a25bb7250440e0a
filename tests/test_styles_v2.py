"""Generator v2: draping on the bust, front-draped tips, layered lengths, the v2 family mix."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from hairsketch.core.bust import Bust
from hairsketch.strands.styles import generate_style
from hairsketch.strands.styles.drape import DRAPE_MODES, SHOULDER_Y, SHOULDER_Z, drape_rule
from hairsketch.strands.styles.families_v2 import V1_FAMILIES, V2_FAMILIES, V2_MIX, family_mix

N_STRANDS, N_VERTICES = 800, 50
#: How deep any vertex but the root may sit inside the bust (world units, about 0.1 mm).
PENETRATION_TOL = 1e-4
DRAPED = ("long_draped", "front_draped", "layered", "loose_waves", "spiral_curls", "tucked", "windswept")


@functools.cache
def bust() -> Bust:
    return Bust.default()


@functools.cache
def style(family: str, seed: int):
    return generate_style(family, seed, n_strands=N_STRANDS, n_vertices=N_VERTICES, bust=bust())


def _tips(strands) -> np.ndarray:
    return strands.points[strands.offsets[1:] - 1].astype(np.float64)


def test_draped_strands_never_penetrate_the_bust():
    worst = {}
    for family in DRAPED:
        for seed in (0,) if family not in ("long_draped", "front_draped") else (0, 1, 2):
            strands, _ = style(family, seed)
            pts = strands.points.astype(np.float64)
            not_root = np.ones(len(pts), bool)
            not_root[strands.offsets[:-1]] = False
            worst[f"{family}#{seed}"] = max(0.0, -float(bust().sdf(pts[not_root]).min()))
    name = max(worst, key=worst.get)
    print(f"worst penetration into the bust: {worst[name]:.2e} units ({name})")
    assert worst[name] <= PENETRATION_TOL, worst


def test_hair_rests_on_the_shoulders():
    # a quarter of the strands that cross the shoulders (beside the neck, out to the arms) touch
    # them: within 1 cm of the bust there, the clearance of the bottom layer
    strands, _ = style("long_draped", 0)
    closest = []
    for i in range(len(strands)):
        q = strands.strand(i).astype(np.float64)
        on = (
            (np.abs(q[:, 0]) > 0.09)
            & (np.abs(q[:, 0]) < 0.2)
            & (q[:, 1] < SHOULDER_Y + 0.06)
            & (q[:, 1] > SHOULDER_Y - 0.06)
        )
        if on.sum() >= 2:
            closest.append(bust().sdf(q[on]).min())
    closest = np.asarray(closest)
    print(f"{len(closest)} strands cross the shoulders, {np.mean(closest < 0.01):.2f} within 1 cm of them")
    assert len(closest) > 0.2 * len(strands) and np.mean(closest < 0.01) >= 0.25


@pytest.mark.parametrize("seed", range(3))
def test_front_draped_tips_lie_in_front_of_the_shoulders(seed):
    strands, p = style("front_draped", seed)
    mode = DRAPE_MODES[p["drape_mode"]]
    assert mode in ("one_side", "both_sides", "all_forward")
    tips = _tips(strands)
    front = drape_rule(strands.roots.astype(np.float64), mode, 1.0 if p["side"] >= 0 else -1.0,
                       p["drape_split"], p["drape_phase"]) > 0  # fmt: skip
    low = tips[:, 1] < SHOULDER_Y - 0.03
    sent = front & low
    ahead = tips[sent, 2] > SHOULDER_Z
    print(f"{mode}: {ahead.mean():.2f} of {sent.sum()} front locks' tips ahead of the shoulders")
    assert sent.sum() > 0.1 * len(tips) and ahead.mean() >= 0.9
    # and the style as a whole has a real share of its low tips in front
    share = float(np.mean(tips[low, 2] > SHOULDER_Z))
    assert share >= (0.2 if mode == "one_side" else 0.35), share


def test_back_draped_tips_stay_behind():
    for seed in range(6):
        strands, p = style("long_draped", seed)
        if DRAPE_MODES[p["drape_mode"]] == "back":
            tips = _tips(strands)
            low = tips[:, 1] < SHOULDER_Y - 0.03
            assert np.mean(tips[low, 2] < SHOULDER_Z + 0.03) >= 0.9
            return
    pytest.fail("no back-draped long_draped style in six seeds")


@pytest.mark.parametrize("seed", range(3))
def test_layered_styles_have_the_stated_length_spread(seed):
    strands, p = style("layered", seed)
    lengths = strands.lengths
    lo, hi = np.percentile(lengths, [5, 95])
    print(f"layered #{seed}: 5th {lo:.3f} (short {p['length_short']:.3f}), 95th {hi:.3f} "
          f"(long {p['length_long']:.3f}, the volume cuts below y 1.22)")  # fmt: skip
    # crown layers at their short length, the under-layer at least 45 cm (0.55 units) or the volume's floor
    assert lo <= 1.2 * p["length_short"]
    assert hi >= min(0.9 * p["length_long"], 0.5)
    assert hi >= 2.0 * lo


def test_crop_is_even_and_10_to_12_cm():
    strands, p = style("crop", 0)
    lengths = strands.lengths
    assert 0.08 <= np.median(lengths) <= 0.15
    assert np.percentile(lengths, 90) / np.percentile(lengths, 10) < 1.6


def test_curls_are_recorded():
    _, p = style("spiral_curls", 0)
    assert p["curl_radius"] == p["curl"] and p["curl_frequency"] == pytest.approx(1.0 / p["curl_period"])
    _, q = style("crop", 0)
    assert q["curl_radius"] == 0.0 and q["curl_frequency"] == 0.0


def test_v1_families_are_unchanged_and_the_v2_mix_favours_long_hair():
    assert set(V1_FAMILIES) < set(V2_FAMILIES)
    assert family_mix(1) == sorted(V1_FAMILIES)
    mix = family_mix(2)
    assert set(mix) == set(V2_FAMILIES) and len(mix) == sum(V2_MIX.values())
    long_ = {
        "long_draped", "front_draped", "layered", "loose_waves", "long_straight", "long_wavy",
        "long_curly", "spiral_curls", "tucked", "middle_part", "side_part", "shoulder_straight",
    }  # fmt: skip
    share = np.mean([f in long_ for f in mix])
    assert share >= 0.5, share
