"""The generator's second set of families (dataset v2): hair that drapes, layers and moves.

Every family here also lowers and roughens the hairline (``hairline_fringe``
up to 2.5 cm-ish of world units on the forehead, a ``widow_peak``, a
``hairline_ripple``) and lifts each root a random 0..``ROOT_OFFSET`` off the
scalp, as real roots sit. The long families drape over the shoulders with
the bust as the collider, each lock to the front or the back by the part
rule of :func:`~hairsketch.strands.styles.drape.drape_rule`.

Parameter names beyond those of ``families.py``:

- ``drape_mode`` an index into ``drape.DRAPE_MODES`` (back, split, one side,
  both sides, all forward), ``drape_split`` the azimuth (radians from the
  face) up to which locks go in front, ``drape_phase`` where the wavering
  boundary between front and back locks falls, ``diagonal`` a sideways sweep
  of the hair down the back;
- ``length_short`` / ``length_long`` a layered cut's crown and under-layer lengths;
- ``tuck`` the strength of the tuck behind the ``side`` ear;
- ``wind`` its strength, ``wind_angle`` its heading (0 toward +x, the bust's
  left, pi/2 toward the back), ``flyaway`` the fraction of flyaway strands and
  ``flyaway_reach`` how far their tips leave the hair;
- ``crop_length`` an even crop's length all over.

World units are about 0.82 m: 0.122 is 10 cm, 0.0098 is 8 mm.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hairsketch.strands.styles import recipes
from hairsketch.strands.styles.drape import DRAPE_MODES, drape_rule, hairline_drop, tuck_push, wind_push
from hairsketch.strands.styles.families import _CURL, _FALL, _SHORT, _WAVE, FAMILIES, Family, _with_part
from hairsketch.strands.styles.head import EX, head_angles, smoothstep

__all__ = ["ROOT_OFFSET", "V1_FAMILIES", "V2_FAMILIES", "V2_MIX", "family_mix"]

#: Roots sit up to this far off the scalp (world units; 8 mm).
ROOT_OFFSET = 0.0098
#: The families of generator version 1 (dataset v1), in their order.
V1_FAMILIES = tuple(FAMILIES)

_LINE = {
    "hairline_fringe": (0.0, 0.025),
    "widow_peak": (0.0, 0.015),
    "hairline_ripple": (0.0, 0.004),
    "hairline_phase": (0.0, 6.283),
}
_LONG = dict(
    _FALL,
    **_LINE,
    hem_y=(1.23, 1.34),
    max_length=(0.72, 0.85),
    part_x=(-0.03, 0.03),
    drape_split=(1.3, 1.9),
    drape_phase=(0.0, 6.283),
    stiffness=(0.035, 0.06),
)


def _v2(recipe, p: dict, drape_mode: str | None = None, steer=None, **extra):
    """A v1 recipe with the v2 hairline, root offset, drape and steering."""
    line = hairline_drop(p["hairline_fringe"], p["widow_peak"], p["hairline_ripple"], p["hairline_phase"])
    drape = None
    if drape_mode is not None:
        side = recipes.side_of(p)
        split, phase = p.get("drape_split", 1.6), p.get("drape_phase", 0.0)
        drape = lambda r: drape_rule(r, drape_mode, side, split, phase)  # noqa: E731
    return dataclasses.replace(
        recipe, hairline=line, root_offset=ROOT_OFFSET, drape=drape, steer=steer, **extra
    )


def _diagonal(p: dict):
    """Hair down the back swept sideways by ``diagonal`` (and nothing else), or None."""
    k = p.get("diagonal", 0.0)
    if abs(k) < 1e-9:
        return None

    def steer(q, step):
        zone = smoothstep(-0.04, -0.08, q[:, 2]) * smoothstep(1.62, 1.5, q[:, 1])
        return (k * zone)[:, None] * EX

    return steer


def _long_draped(p):
    mode = DRAPE_MODES[p["drape_mode"]]
    return _v2(recipes.falling(_with_part(p), p["hem_y"]), p, mode, _diagonal(p))


def _layered(p):
    base = recipes.falling(_with_part(p), 1.2)
    short, long_ = p["length_short"], p["length_long"]

    def length(r):
        _, el = head_angles(r)
        # the crown gets the short layers, the nape the long under-layer, the face a step between
        t = smoothstep(-0.25, 1.05, el)
        az = np.abs(head_angles(r)[0])
        face = smoothstep(1.2, 0.5, az) * 0.25
        return long_ + (short - long_) * np.clip(t + face * (1 - t), 0.0, 1.0)

    base = dataclasses.replace(base, length=length, hem=None, tip_jitter=0.15)
    return _v2(base, p, DRAPE_MODES[p["drape_mode"]])


def _tucked(p):
    side = recipes.side_of(p)
    base = recipes.falling(_with_part(p), p["hem_y"])
    k = p["tuck"]
    return _v2(base, p, "split", lambda q, step: tuck_push(q, side, k))


def _windswept(p):
    a = p["wind_angle"]
    d = np.array([np.cos(a), 0.15, -np.sin(a)])
    d /= np.linalg.norm(d)
    base = recipes.falling(_with_part(p), p["hem_y"])
    strength = p["wind"]
    return _v2(
        base,
        p,
        "back",
        lambda q, step: wind_push(q, step, base.n_steps, d, strength),
        flyaways=(p["flyaway"], p["flyaway_reach"]),
        wind=tuple(float(x) for x in d),
    )


def _crop(p):
    q = dict(p, length_top=p["crop_length"], length_sides=p["crop_length"] * 0.92)
    return _v2(recipes.cropped(q, "fade"), p)


def _curly(p):
    return _v2(recipes.falling(_with_part(p), p["hem_y"]), p, DRAPE_MODES[p["drape_mode"]])


def _add(name, summary, ranges, length_range, median_range, build):
    # v1's ``drape`` (the share of side hair in front) is replaced by the drape rule here
    ranges = {k: v for k, v in ranges.items() if k != "drape"}
    FAMILIES[name] = Family(name, summary, ranges, tuple(length_range), tuple(median_range), build)


_add(
    "long_draped",
    "Long hair resting on the shoulders: locks before the part split slide to the chest, the rest "
    "falls behind, sometimes swept diagonally across the back.",
    dict(_LONG, drape_mode=(0, 1), diagonal=(-0.5, 0.5)),
    (0.02, 0.9),
    (0.3, 0.75),
    _long_draped,
)
_add(
    "front_draped",
    "Long hair brought forward over the shoulders onto the chest: on one side, on both, or all of it.",
    dict(_LONG, drape_mode=(2, 4), drape_split=(1.7, 2.4), side=(-1.0, 1.0), part_offset=(0.0, 0.04)),
    (0.02, 0.9),
    (0.3, 0.75),
    _long_draped,
)
_add(
    "layered",
    "A layered cut: short crown layers (10-20 cm) over a long under-layer (45-70 cm) that drapes.",
    dict(
        _FALL,
        **_LINE,
        length_short=(0.12, 0.25),
        length_long=(0.55, 0.85),
        part_offset=(0.0, 0.04),
        side=(-1.0, 1.0),
        drape_mode=(0, 3),
        drape_split=(1.3, 2.0),
        drape_phase=(0.0, 6.283),
        clump=(0.3, 0.5),
    ),
    (0.02, 0.9),
    (0.15, 0.6),
    _layered,
)
_add(
    "tucked",
    "Shoulder-length to long hair with a side part, tucked behind one ear.",
    dict(
        _FALL,
        **_LINE,
        hem_y=(1.3, 1.5),
        max_length=(0.55, 0.75),
        part_offset=(0.025, 0.05),
        side=(-1.0, 1.0),
        tuck=(1.0, 1.8),
        drape_split=(1.2, 1.6),
        drape_phase=(0.0, 6.283),
    ),
    (0.01, 0.8),
    (0.18, 0.6),
    _tucked,
)
_add(
    "windswept",
    "Side-swept hair in the wind: the hair leaves the head sideways, with flyaway strands.",
    dict(
        _FALL,
        **_LINE,
        hem_y=(1.3, 1.55),
        max_length=(0.45, 0.7),
        part_offset=(0.03, 0.055),
        side=(-1.0, 1.0),
        wind=(0.3, 0.8),
        wind_angle=(-0.6, 3.74),
        flyaway=(0.03, 0.1),
        flyaway_reach=(0.03, 0.08),
    ),
    (0.01, 0.85),
    (0.15, 0.6),
    _windswept,
)
_add(
    "crop",
    "An even crop, 10-12 cm all over, combed down from the crown.",
    dict(
        _SHORT,
        **_LINE,
        crop_length=(0.122, 0.146),
        lift=(0.15, 0.35),
        lift_sides=(0.1, 0.25),
        stiffness=(0.04, 0.07),
        gravity=(0.4, 0.8),
        clumps=(120, 250),
        volume=(0.004, 0.01),
        frizz=(0.0005, 0.0012),
    ),
    (0.002, 0.16),
    (0.08, 0.15),
    _crop,
)
_add(
    "spiral_curls",
    "Tight spiral ringlets (radius 1-1.6 cm, a turn every 4-6 cm) to the shoulders or below.",
    dict(
        {**_FALL, **_CURL, **_LINE},
        curl=(0.012, 0.02),
        curl_period=(0.05, 0.075),
        roundness=(0.85, 1.0),
        clump=(0.6, 0.85),
        clumps=(90, 180),
        hem_y=(1.3, 1.5),
        max_length=(0.55, 0.75),
        part_x=(-0.03, 0.03),
        drape_mode=(0, 1),
        drape_split=(1.3, 1.8),
        drape_phase=(0.0, 6.283),
    ),
    (0.01, 2.4),
    (0.3, 1.5),
    _curly,
)
_add(
    "loose_waves",
    "Long loose waves (radius 1.2-2.5 cm, a wave every 10-16 cm) that drape over the shoulders.",
    dict(
        {**_LONG, **_WAVE},
        curl=(0.015, 0.03),
        curl_period=(0.12, 0.2),
        roundness=(0.0, 0.3),
        curl_start=(0.04, 0.1),
        drape_mode=(0, 3),
        side=(-1.0, 1.0),
    ),
    (0.02, 1.2),
    (0.3, 0.85),
    _long_draped,
)

#: The families of generator version 2.
V2_FAMILIES = tuple(FAMILIES)
#: Relative weights of the families in a v2 build: long, draped and layered hair is about half.
V2_MIX = {
    **{f: 1 for f in V1_FAMILIES},
    "long_straight": 2,
    "long_wavy": 2,
    "long_draped": 4,
    "front_draped": 4,
    "layered": 4,
    "tucked": 2,
    "windswept": 2,
    "crop": 2,
    "spiral_curls": 2,
    "loose_waves": 3,
}


def family_mix(version: int) -> list[str]:
    """The families of a build of dataset ``version`` in their round-robin order (repeats = weight).

    Version 1 is every v1 family once, sorted; version 2 interleaves each
    family as often as its :data:`V2_MIX` weight, sorted within each round.
    """
    if version == 1:
        return sorted(V1_FAMILIES)
    if version != 2:
        raise ValueError(f"unknown dataset version {version!r}; choose 1 or 2")
    top = max(V2_MIX.values())
    order = []
    for k in range(top):
        order += sorted(f for f, w in V2_MIX.items() if w > k)
    return order
