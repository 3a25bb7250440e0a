"""The style families: documented parameter ranges and the recipe each one builds.

Every family samples each parameter uniformly from its range (an integer
when both ends are integers), in sorted name order, so a seed fixes the
style. ``length_range`` is the documented envelope of the measured strand
arc lengths (after the haircut, curls and clipping to the volume); the tests
hold every family to it.

Parameter names (world units are about 0.82 m; angles in radians):

- ``max_length`` guide length before the haircut; ``hem_y`` cut height,
  ``hem_tilt`` (> 0: longer in front), ``hem_curve`` (> 0: shorter at the sides),
  ``ragged`` per-strand spread of the cut;
- ``part_x`` / ``part_offset`` and ``side`` (sign) the part line; ``lift`` the
  root angle above the scalp (``lift_sides`` off the top region);
- ``stiffness`` persistence length at the root, ``gravity``, ``comb`` and
  ``comb_decay`` the combing weight and its fade with arc length;
- ``volume`` extra clearance of the upper hair; ``clumps`` count and
  ``clump`` strength (pull to the clump centre at the tip), ``clump_power``;
- ``curl`` amplitude, ``curl_period`` arc length per wave or turn,
  ``roundness`` (0 wave, 1 helix), ``curl_start``; ``frizz`` tip noise;
- ``length_top`` / ``length_sides`` short-hair lengths by region; ``fringe_y``
  the fringe's cut height, ``fringe_width`` its azimuth half-width,
  ``fringe_length`` its length when swept.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hairsketch.strands.styles import recipes
from hairsketch.strands.styles.build import Recipe

__all__ = ["Family", "FAMILIES", "sample_params"]


@dataclass(frozen=True)
class Family:
    """A hairstyle family."""

    name: str
    summary: str
    ranges: dict[str, tuple[float, float]]
    """Parameter name -> (low, high), sampled uniformly."""
    length_range: tuple[float, float]
    """Every strand's measured arc length lies in this range (world units)."""
    median_range: tuple[float, float]
    """The median strand arc length of a style lies in this range (world units)."""
    build: Callable[[dict], Recipe]
    gather: str | None = None
    """None for grown styles, ``"ponytail"`` or ``"bun"`` for gathered ones."""


def sample_params(family: Family, rng: np.random.Generator) -> dict:
    """One uniform draw of every parameter of the family, in sorted name order."""
    out = {}
    for name in sorted(family.ranges):
        lo, hi = family.ranges[name]
        if isinstance(lo, int) and isinstance(hi, int):
            out[name] = int(rng.integers(lo, hi + 1))
        else:
            out[name] = float(rng.uniform(lo, hi))
    return out


def _with_part(p: dict) -> dict:
    """Resolve ``part_offset`` and ``side`` into ``part_x``."""
    q = dict(p)
    if "part_offset" in q:
        q["part_x"] = recipes.side_of(q) * q["part_offset"]
    return q


_FALL = {
    "lift": (0.1, 0.3),
    "stiffness": (0.04, 0.08),
    "ragged": (0.003, 0.01),
    "volume": (0.006, 0.014),
    "clumps": (150, 300),
    "clump": (0.2, 0.4),
    "frizz": (0.0005, 0.0018),
    "hem_tilt": (-0.2, 0.4),
    "hem_curve": (-1.0, 2.0),
    "drape": (0.0, 0.6),
}
_WAVE = {
    "curl": (0.008, 0.016),
    "curl_period": (0.08, 0.13),
    "roundness": (0.1, 0.4),
    "curl_start": (0.06, 0.12),
}
_CURL = {
    "curl": (0.01, 0.018),
    "curl_period": (0.03, 0.05),
    "roundness": (0.7, 1.0),
    "curl_start": (0.02, 0.05),
    "volume": (0.015, 0.03),
    "lift": (0.3, 0.6),
    "clump": (0.5, 0.8),
    "clumps": (150, 300),
    "frizz": (0.001, 0.003),
}
_SHORT = {
    "lift": (0.25, 0.6),
    "lift_sides": (0.2, 0.4),
    "stiffness": (0.06, 0.12),
    "gravity": (0.1, 0.4),
    "clumps": (150, 300),
    "clump": (0.2, 0.5),
    "volume": (0.002, 0.006),
}

FAMILIES: dict[str, Family] = {}


def _add(name, summary, ranges, length_range, median_range, build, gather=None):
    FAMILIES[name] = Family(
        name, summary, dict(ranges), tuple(length_range), tuple(median_range), build, gather
    )


_add(
    "buzz",
    "Buzz cut or crop: a few millimetres on the sides, a little more on top, radiating from the crown.",
    dict(
        _SHORT,
        length_top=(0.008, 0.03),
        length_sides=(0.003, 0.01),
        stiffness=(0.15, 0.3),
        gravity=(0.0, 0.1),
        clumps=(300, 600),
        clump=(0.1, 0.3),
    ),
    (0.0008, 0.035),
    (0.002, 0.015),
    lambda p: recipes.cropped(p, "fade"),
)
_add(
    "pixie",
    "Pixie: short tapered back and sides, a longer top and a fringe swept across the forehead.",
    dict(
        _SHORT,
        length_top=(0.035, 0.07),
        length_sides=(0.012, 0.025),
        fringe_length=(0.07, 0.11),
        side=(-1.0, 1.0),
        frizz=(0.0003, 0.0008),
    ),
    (0.004, 0.13),
    (0.008, 0.03),
    lambda p: recipes.cropped(p, "pixie"),
)
_add(
    "bob",
    "Bob: jaw-length, cut level or A-line (longer in front), with body.",
    dict(
        _FALL,
        hem_y=(1.6, 1.665),
        hem_tilt=(0.0, 0.5),
        hem_curve=(-1.0, 1.0),
        part_x=(-0.035, 0.035),
        max_length=(0.35, 0.4),
        stiffness=(0.04, 0.07),
        volume=(0.008, 0.016),
        ragged=(0.002, 0.006),
    ),
    (0.002, 0.42),
    (0.08, 0.25),
    lambda p: recipes.falling(p, p["hem_y"]),
)
_add(
    "shoulder_straight",
    "Straight hair cut at the shoulders.",
    dict(_FALL, hem_y=(1.42, 1.5), max_length=(0.5, 0.6), part_x=(-0.03, 0.03)),
    (0.05, 0.65),
    (0.22, 0.5),
    lambda p: recipes.falling(p, p["hem_y"]),
)
_add(
    "long_straight",
    "Long straight hair to the chest.",
    dict(_FALL, hem_y=(1.22, 1.36), max_length=(0.7, 0.8), part_x=(-0.02, 0.02)),
    (0.15, 0.85),
    (0.35, 0.75),
    lambda p: recipes.falling(p, p["hem_y"]),
)
_add(
    "long_wavy",
    "Long hair with soft S-waves that grow in below the ears.",
    dict(_FALL, **_WAVE, hem_y=(1.22, 1.38), max_length=(0.7, 0.8), part_x=(-0.03, 0.03)),
    (0.15, 1.05),
    (0.35, 0.75),
    lambda p: recipes.falling(p, p["hem_y"]),
)
_add(
    "long_curly",
    "Long curly hair: helical ringlets per clump, with volume.",
    dict(_FALL, **_CURL, hem_y=(1.3, 1.45), max_length=(0.6, 0.7), part_x=(-0.03, 0.03)),
    (0.1, 2.2),
    (0.35, 1.3),
    lambda p: recipes.falling(p, p["hem_y"]),
)
_add(
    "afro",
    "Afro: tight coils standing out from the scalp to a rounded volume.",
    {
        "radius": (0.17, 0.22),
        "lift_center": (0.02, 0.05),
        "lift": (1.0, 1.4),
        "curl": (0.005, 0.01),
        "curl_period": (0.012, 0.022),
        "roundness": (0.85, 1.0),
        "curl_start": (0.0, 0.006),
        "curl_ramp": (0.008, 0.012),
        "clumps": (250, 500),
        "clump": (0.4, 0.7),
        "frizz": (0.002, 0.004),
        "stiffness": (0.1, 0.2),
        "gravity": (0.05, 0.15),
    },
    (0.008, 0.75),
    (0.06, 0.35),
    recipes.volume,
)
_add(
    "side_part",
    "Medium to long hair with a side part; the top sweeps over to the far side.",
    dict(_FALL, hem_y=(1.38, 1.62), max_length=(0.55, 0.7), part_offset=(0.03, 0.05), side=(-1.0, 1.0)),
    (0.01, 0.8),
    (0.14, 0.55),
    lambda p: recipes.falling(_with_part(p), p["hem_y"]),
)
_add(
    "middle_part",
    "Medium to long hair parted in the middle, falling either side of the face.",
    dict(_FALL, hem_y=(1.3, 1.55), max_length=(0.6, 0.75), part_x=(-0.004, 0.004)),
    (0.03, 0.8),
    (0.18, 0.6),
    lambda p: recipes.falling(p, p["hem_y"]),
)
_add(
    "bangs",
    "A blunt fringe cut at the brows over a bob or longer hair.",
    dict(
        _FALL,
        hem_y=(1.35, 1.64),
        max_length=(0.55, 0.7),
        part_x=(-0.02, 0.02),
        fringe_y=(1.765, 1.8),
        fringe_width=(0.7, 0.95),
    ),
    (0.003, 0.75),
    (0.1, 0.5),
    lambda p: recipes.falling(p, p["hem_y"], fringe="blunt"),
)
_add(
    "side_swept",
    "A deep side part with a long fringe swept across the forehead.",
    dict(
        _FALL,
        hem_y=(1.4, 1.62),
        max_length=(0.55, 0.7),
        part_offset=(0.035, 0.055),
        side=(-1.0, 1.0),
        fringe_length=(0.07, 0.11),
        fringe_width=(0.6, 0.85),
    ),
    (0.008, 0.7),
    (0.13, 0.45),
    lambda p: recipes.falling(_with_part(p), p["hem_y"], fringe="swept"),
)
_add(
    "undercut",
    "Undercut: buzzed sides and back under a long top slicked back or to one side.",
    dict(
        _SHORT,
        length_top=(0.08, 0.15),
        length_sides=(0.003, 0.01),
        top_width=(0.045, 0.065),
        top_y=(1.79, 1.82),
        sweep=(-1.0, 1.0),
        side=(-1.0, 1.0),
        lift=(0.25, 0.5),
        stiffness=(0.025, 0.045),
        gravity=(0.4, 0.7),
        comb=(1.0, 1.5),
        comb_decay=(0.06, 0.12),
        clumps=(80, 160),
        clump=(0.3, 0.6),
        volume=(0.004, 0.01),
    ),
    (0.0008, 0.18),
    (0.002, 0.025),
    lambda p: recipes.cropped(p, "undercut"),
)
_add(
    "mohawk",
    "Mohawk: an upright strip of spiked hair along the midline over buzzed sides.",
    dict(
        _SHORT,
        strip_width=(0.018, 0.03),
        length_top=(0.06, 0.13),
        length_sides=(0.003, 0.008),
        rake=(0.0, 0.4),
        lift=(1.3, 1.55),
        stiffness=(0.15, 0.3),
        stiffness_tip=(0.1, 0.2),
        gravity=(0.02, 0.1),
        comb=(0.5, 1.0),
        clumps=(300, 600),
        clump=(0.75, 0.95),
        clump_power=(0.6, 1.0),
    ),
    (0.0008, 0.14),
    (0.002, 0.012),
    lambda p: recipes.cropped(p, "mohawk"),
)
_add(
    "asymmetric",
    "Asymmetric cut: a deep side part, short on one side and long on the other, cut on a diagonal.",
    dict(
        _FALL,
        hem_y=(1.6, 1.68),
        asym=(1.0, 1.8),
        max_length=(0.45, 0.55),
        part_offset=(0.04, 0.06),
        side=(-1.0, 1.0),
        hem_curve=(0.0, 0.0),
        hem_tilt=(0.0, 0.2),
        short_length=(0.015, 0.03),
    ),
    (0.008, 0.6),
    (0.06, 0.35),
    lambda p: recipes.falling(
        _with_part(p), p["hem_y"], slope=recipes.side_of(p) * p["asym"], min_length=p["short_length"]
    ),
)


def _ponytail(p: dict):
    from hairsketch.strands.styles.gather import Gather
    from hairsketch.strands.styles.groom import Growth

    return Gather(
        kind="ponytail",
        tie_height=p["tie_height"],
        tie_radius=p["tie_radius"],
        tail_length=(0.75 * p["tail_length"], p["tail_length"]),
        tail_flare=p["tail_flare"],
        tail_growth=Growth(p["stiffness"], 0.02, 0.02, 0.3, 0.02, 1.0, 0.0),
        n_clumps=p["clumps"],
        clump=(0.2, p["clump"]),
        curl=recipes._curl(p),
        frizz=p["frizz"],
    )


def _bun(p: dict):
    from hairsketch.strands.styles.gather import Gather

    return Gather(
        kind="bun",
        tie_height=p["tie_height"],
        bun_radius=p["bun_radius"],
        bun_thickness=p["bun_thickness"],
        bun_turns=p["bun_turns"],
        frizz=p["frizz"],
    )


_add(
    "ponytail",
    "Ponytail: hair slicked back to a tie on the back of the head, then a tail falling from it.",
    {
        "tie_height": (0.1, 0.75),
        "tie_radius": (0.012, 0.018),
        "tail_length": (0.18, 0.38),
        "tail_flare": (2.5, 4.0),
        "stiffness": (0.03, 0.07),
        "clumps": (40, 90),
        "clump": (0.3, 0.6),
        "curl": (0.0, 0.01),
        "curl_period": (0.06, 0.12),
        "roundness": (0.0, 0.6),
        "frizz": (0.0005, 0.0015),
    },
    (0.1, 0.72),
    (0.22, 0.55),
    _ponytail,
    gather="ponytail",
)
_add(
    "bun",
    "Bun: hair slicked to the crown or the back and coiled into a round bun.",
    {
        "tie_height": (0.45, 1.1),
        "bun_radius": (0.022, 0.034),
        "bun_thickness": (0.014, 0.022),
        "bun_turns": (1.0, 2.5),
        "frizz": (0.0003, 0.001),
    },
    (0.08, 0.85),
    (0.2, 0.55),
    _bun,
    gather="bun",
)


# the second set of families (dataset v2) registers itself in FAMILIES
from hairsketch.strands.styles import families_v2  # noqa: E402, F401
