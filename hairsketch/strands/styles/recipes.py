"""Recipe builders shared by the families: falling hair with a haircut, short crops, volumes.

Each builder reads a family's sampled parameter dict ``p`` (names documented
with the family ranges in ``families.py``) and returns a :class:`Recipe`.
"""

from __future__ import annotations

import numpy as np

from hairsketch.strands.styles.build import Curl, Recipe
from hairsketch.strands.styles.groom import Growth
from hairsketch.strands.styles.head import (
    EX,
    EY,
    EZ,
    HEAD_CENTER,
    crown_comb,
    head_angles,
    part_comb,
    smoothstep,
)

__all__ = ["falling", "cropped", "volume", "fringe_mask", "side_of"]


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def side_of(p: dict) -> float:
    """+1 or -1 from the parameter ``side`` in [-1, 1] (which way a part or sweep goes)."""
    return 1.0 if p.get("side", 1.0) >= 0 else -1.0


def fringe_mask(roots: np.ndarray, width: float, depth: float = 0.035) -> np.ndarray:
    """1 for roots on the front of the scalp (azimuth within ``width`` rad, ahead of z = depth)."""
    az, _ = head_angles(roots)
    return smoothstep(width, width * 0.8, np.abs(az)) * smoothstep(depth - 0.01, depth + 0.01, roots[:, 2])


def _front_guard(roots, comb, strength: float = 0.8):
    """Turn the combing of roots at the front hairline away from the face (sideways and back)."""
    front = smoothstep(0.03, 0.08, roots[:, 2])[:, None]
    side = np.where(roots[:, 0] >= 0, 1.0, -1.0)[:, None] * EX
    return _unit(comb + strength * front * (0.7 * side - 0.5 * EZ))


def _curl(p: dict) -> Curl:
    period = p.get("curl_period", 0.1)
    return Curl(
        amplitude=(0.5 * p.get("curl", 0.0), p.get("curl", 0.0)),
        period=(0.8 * period, 1.2 * period),
        roundness=(p.get("roundness", 0.0) * 0.7, p.get("roundness", 0.0)),
        start=(p.get("curl_start", 0.05) * 0.6, p.get("curl_start", 0.05)),
        ramp=p.get("curl_ramp", 0.06),
    )


def _growth(p: dict, gravity: float = 1.0, hug: float = 1.0, press: float = 1.5) -> Growth:
    return Growth(
        persistence_root=p.get("stiffness", 0.06),
        persistence_tip=p.get("stiffness_tip", 0.035),
        persistence_decay=0.05,
        comb=p.get("comb", 1.0),
        comb_decay=p.get("comb_decay", 0.09),
        gravity=p.get("gravity", gravity),
        hug=hug,
        press=p.get("press", press),
    )


def falling(
    p: dict, hem_y, fringe: str | None = None, slope: float = 0.0, min_length: float = 0.008
) -> Recipe:
    """Hair that falls from a part under gravity and is cut at a hem.

    hem_y : the cut height; the hem is ``y = hem_y - hem_tilt z + hem_curve x^2 + slope x``
    fringe : None, ``"blunt"`` (combed forward, cut at ``fringe_y``) or ``"swept"``
        (combed across the forehead toward ``side``, ``fringe_length`` long)
    """
    part = p.get("part_x", 0.0)
    side = side_of(p)
    width = p.get("fringe_width", 0.8)
    tilt, curve = p.get("hem_tilt", 0.0), p.get("hem_curve", 0.0)

    def fr(r):
        return fringe_mask(r, width) if fringe else np.zeros(len(r))

    def comb(r, n):
        c = _front_guard(r, part_comb(r, part))
        if fringe:
            f = fr(r)[:, None]
            fc = EZ - 0.6 * EY if fringe == "blunt" else side * EX + 0.2 * EZ - 0.6 * EY
            c = _unit((1 - f) * c + f * fc)
        return c

    def length(r):
        if fringe == "swept":
            f = fr(r)
            return p["max_length"] * (1 - f) + p["fringe_length"] * f
        return np.full(len(r), p["max_length"])

    def hem(q, r):
        h = q[:, 1] - (hem_y - tilt * q[:, 2] + curve * q[:, 0] ** 2 + slope * q[:, 0])
        if fringe == "blunt":
            f = fringe_mask(r, width) > 0.5
            h = np.where(f, q[:, 1] - p["fringe_y"] + 0.02 * (q[:, 0] / 0.07) ** 2, h)
        elif fringe == "swept":
            h = np.where(fringe_mask(r, width) > 0.5, 1.0, h)
        return h

    def region(r):
        lab = ((r[:, 0] > part) & (r[:, 2] > -0.04)).astype(np.int64)
        return np.where(fr(r) > 0.5, 2, lab)

    base = _growth(p)

    def growth(r):
        # fringe hair is combed flat: shorter persistence, stronger combing and gravity
        f = fr(r)
        return Growth(
            persistence_root=base.persistence_root * (1 - 0.5 * f),
            persistence_tip=base.persistence_tip * (1 - 0.4 * f),
            persistence_decay=base.persistence_decay,
            comb=base.comb * (1 + f),
            comb_decay=base.comb_decay,
            gravity=base.gravity * (1 + 0.5 * f),
            hug=base.hug,
            press=base.press,
        )

    return Recipe(
        length=length,
        comb=comb,
        lift=lambda r: p["lift"] * (1 - 0.6 * fr(r)),
        growth=growth if fringe else base,
        clearance_scale=(lambda r: 1.0 - 0.8 * fr(r)) if fringe else None,
        region=region,
        hem=hem,
        hem_jitter=p.get("ragged", 0.006),
        min_length=min_length,
        offset=0.004,
        volume=p.get("volume", 0.01),
        n_clumps=p.get("clumps", 150),
        clump=(0.15, p.get("clump", 0.4)),
        curl=_curl(p),
        frizz=p.get("frizz", 0.001),
        face_guard=(lambda r: 1.0 - fr(r)) if fringe else None,
        face_side=lambda r: np.where(r[:, 0] > part, 1.0, -1.0),
        drape_front=p.get("drape", 0.3),
    )


def cropped(p: dict, regions: str = "fade") -> Recipe:
    """Short hair whose length is set by region rather than by a cut.

    regions : ``"fade"`` (``length_top`` on top fading to ``length_sides``),
        ``"undercut"`` (a long top patch over buzzed sides), ``"mohawk"`` (an
        upright midline strip over buzzed sides) or ``"pixie"`` (fade plus a
        long swept front).
    """
    side = side_of(p)
    top_lo, top_hi = p.get("top_line", (0.45, 0.75))

    def top_mask(r):
        az, el = head_angles(r)
        if regions == "mohawk":
            return smoothstep(p["strip_width"] + 0.006, p["strip_width"] - 0.004, np.abs(r[:, 0])) * (
                r[:, 1] > 1.7
            )
        if regions == "undercut":
            return smoothstep(p["top_width"] + 0.006, p["top_width"] - 0.004, np.abs(r[:, 0])) * (
                smoothstep(p["top_y"] - 0.005, p["top_y"] + 0.005, r[:, 1])
            )
        return smoothstep(top_lo, top_hi, el)

    def length(r):
        m = top_mask(r)
        out = p["length_sides"] + (p["length_top"] - p["length_sides"]) * m
        if regions == "pixie":
            f = fringe_mask(r, 0.9, 0.02)
            out = out * (1 - f) + p["fringe_length"] * f
        return out

    def comb(r, n):
        c = crown_comb(r)
        if regions == "mohawk":
            up = _unit(0.3 * np.asarray(n, np.float64) + 0.7 * EY + p["rake"] * (-EZ))
            m = top_mask(r)[:, None]
            return _unit((1 - m) * c + m * up)
        if regions == "undercut":
            sweep = {0: -EZ, 1: side * EX - 0.4 * EZ}[int(p["sweep"] > 0)]
            m = top_mask(r)[:, None]
            return _unit((1 - m) * c + m * (sweep + 0.0 * EY))
        if regions == "pixie":
            f = fringe_mask(r, 0.9, 0.02)[:, None]
            return _unit((1 - f) * c + f * (side * EX + 0.6 * EZ - 0.2 * EY))
        return c

    def lift(r):
        m = top_mask(r)
        return p["lift_sides"] + (p["lift"] - p["lift_sides"]) * m

    def region(r):
        return (
            (top_mask(r) > 0.5).astype(np.int64)
            if regions in ("undercut", "mohawk")
            else np.zeros(len(r), np.int64)
        )

    hug = 0.0 if regions == "mohawk" else 1.0
    return Recipe(
        length=length,
        comb=comb,
        lift=lift,
        growth=_growth(p, gravity=p.get("gravity", 0.3), hug=hug, press=0.0 if regions == "mohawk" else 1.5),
        region=region,
        offset=p.get("offset", 0.0015),
        volume=p.get("volume", 0.004),
        n_clumps=p.get("clumps", 200),
        clump=(0.1, p.get("clump", 0.4)),
        clump_power=p.get("clump_power", 1.0),
        curl=_curl(p),
        frizz=p.get("frizz", 0.0004),
        tip_jitter=p.get("tip_jitter", 0.2),
        min_length=0.002,
        taper=0.7,
        face_guard=(lambda r: 1.0 - fringe_mask(r, 0.9, 0.02)) if regions == "pixie" else None,
    )


def volume(p: dict) -> Recipe:
    """An afro: tight coils standing out from the scalp to an ellipsoidal envelope."""
    c = HEAD_CENTER + np.array([0.0, p["lift_center"], -0.02])
    radii = np.array([1.0, 0.95, 1.0]) * p["radius"]

    def length(r):
        q = (np.asarray(r, np.float64) - c) / radii
        rho = np.linalg.norm(q, axis=1)
        dist = np.linalg.norm(np.asarray(r, np.float64) - c, axis=1)
        return np.clip((1.0 / np.maximum(rho, 1e-6) - 1.0) * dist, 0.02, 0.25)

    def comb(r, n):
        return _unit(np.asarray(r, np.float64) - c + 0.3 * np.asarray(n, np.float64) * p["radius"])

    return Recipe(
        length=length,
        comb=comb,
        lift=lambda r: np.full(len(r), p["lift"]),
        growth=_growth(p, gravity=p.get("gravity", 0.1), hug=0.0, press=0.0),
        offset=0.003,
        volume=0.0,
        n_clumps=p["clumps"],
        clump=(0.2, p["clump"]),
        clump_power=0.6,
        curl=_curl(p),
        frizz=p["frizz"],
        flyaway=0.05,
        tip_jitter=0.15,
        taper=0.7,
    )
