"""Hair that meets the body and the air: shoulder draping, tucks, wind, flyaways, hairlines.

The bust is the collider: every grown vertex is projected out of its signed
distance (``groom.grow_chains`` per segment, ``build.finish`` per strand), so
hair that reaches the shoulders rests on them. The steering fields here
decide *where it goes from there*: each lock is sent to the front of the
shoulders (onto the chest) or behind them by a part rule
(:func:`drape_rule`), and :func:`drape_push` turns it that way already
above the shoulder, so that it slides off in a curve instead of bending
where it lands.

All fields are pure functions of points (N, 3) in the canonical frame
(y up, the face toward +z), vectorized over chains.
"""

from __future__ import annotations

import numpy as np

from hairsketch.strands.styles.head import EX, EZ, head_angles, smoothstep

__all__ = [
    "SHOULDER_Y",
    "SHOULDER_Z",
    "DRAPE_MODES",
    "drape_rule",
    "drape_push",
    "tuck_push",
    "wind_push",
    "hairline_drop",
    "flyaway_offsets",
]

#: The top of the shoulders (world y) and the plane between their front and back (world z).
SHOULDER_Y = 1.5
SHOULDER_Z = -0.02
#: Where each lock goes at the shoulders: ``drape_mode`` indexes this tuple.
DRAPE_MODES = ("back", "split", "one_side", "both_sides", "all_forward")


def drape_rule(roots: np.ndarray, mode: str, side: float, split: float, phase: float = 0.0) -> np.ndarray:
    """+1 (drape in front of the shoulders) or -1 (behind them) for each lock's root.

    The part rule: a lock goes to the front when its root's azimuth
    (0 at the face, pi at the back) is within ``split`` radians of the face,
    on the sides the mode allows; the boundary wavers from lock to lock
    (``0.18 sin(9 az + phase)``), so the front and back locks interleave
    there as real hair does when it is parted over the shoulder by hand.

    roots : (N, 3); mode : one of :data:`DRAPE_MODES`; side : +-1, the side of
    ``one_side``; split : radians in (0, pi]
    returns : (N,) float64 of +-1
    """
    az, _ = head_angles(roots)
    edge = split + 0.18 * np.sin(9.0 * az + phase)
    ahead = np.abs(az) < edge
    if mode == "back":
        ahead = np.zeros(len(az), bool)
    elif mode == "one_side":
        ahead &= np.sign(np.asarray(roots)[:, 0]) == np.sign(side)
    elif mode == "all_forward":
        ahead = np.abs(az) < max(split, 2.7) + 0.1 * np.sin(9.0 * az + phase)
    elif mode not in ("split", "both_sides"):
        raise ValueError(f"unknown drape mode {mode!r}; choose one of {DRAPE_MODES}")
    return np.where(ahead, 1.0, -1.0)


def drape_push(points: np.ndarray, front, strength: float = 1.0) -> np.ndarray:
    """Steering (N, 3) that takes hair over the front (``front`` +1) or the back (-1) of the shoulders.

    The zone starts at the jaw (y 1.72), so that hair is turned while it is
    still beside the neck, and covers the shoulders down to the chest (y 1.3).
    Within it each chain is drawn toward a depth in front of the chest
    (z 0.1) or behind the back (z -0.13), the harder the farther it is from
    it, and sideways toward the side of the neck (``|x|`` 0.1, where the
    shoulder is lowest), so that a lock from the back of the head comes
    forward around the neck instead of sliding out along the shoulder to the
    arm. Below the shoulders the pull fades and the chain falls onto the
    chest or the back, which hold it (the SDF).
    """
    p = np.asarray(points, np.float64)
    f = np.asarray(front, np.float64)
    zone = smoothstep(1.3, 1.42, p[:, 1]) * smoothstep(1.72, 1.6, p[:, 1])
    # front locks are steered from the midline out (a lock from the nape comes round the neck)
    inner = np.where(f > 0, 1.0, smoothstep(0.02, 0.05, np.abs(p[:, 0])))
    zone = zone * inner * smoothstep(0.32, 0.26, np.abs(p[:, 0]))
    target = np.where(f > 0, 0.1, -0.13)
    gap = np.clip((target - p[:, 2]) / 0.06, -1.0, 1.0)
    sx = np.where(p[:, 0] >= 0, 1.0, -1.0)
    # toward |x| = 0.1 beside the neck: hard for locks that must cross the shoulder
    lateral = sx * np.clip((0.1 - np.abs(p[:, 0])) / 0.04, -1.0, 1.0) * np.where(f > 0, 1.2, 0.4)
    # once in front of the shoulders a lock is let go, to spread over the chest
    lateral = lateral * np.where(f > 0, smoothstep(0.06, 0.0, p[:, 2]), 1.0)
    return (strength * zone)[:, None] * (1.6 * gap[:, None] * EZ + lateral[:, None] * EX)


def tuck_push(points: np.ndarray, side: float, strength: float = 1.0) -> np.ndarray:
    """Steering (N, 3) that tucks hair on ``side`` (+-1) behind the ear.

    Hair beside the face on that side, from the temple down, ahead of the
    back of the ear, is drawn toward a point just behind the top of the ear
    (where tucked hair gathers), and leaves it falling down behind the ear.
    """
    p = np.asarray(points, np.float64)
    way = np.array([side * 0.088, 1.765, -0.055])
    zone = smoothstep(0.0, 0.03, side * p[:, 0]) * smoothstep(1.62, 1.7, p[:, 1])
    zone = zone * smoothstep(-0.06, -0.035, p[:, 2])
    d = way - p
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    return (2.0 * strength * zone)[:, None] * d


def wind_push(
    points: np.ndarray, step: int, n_steps: int, direction: np.ndarray, strength: float
) -> np.ndarray:
    """A steady wind (N, 3): ``strength`` along the unit ``direction``, growing along each chain."""
    w = strength * (step / max(n_steps, 1)) ** 0.7
    return np.broadcast_to(w * np.asarray(direction, np.float64), np.shape(points)).copy()


def hairline_drop(fringe: float, peak: float, ripple: float, phase: float):
    """The hairline's drop at each azimuth (degrees): a low fringe, a widow's peak, an uneven edge.

    fringe : how far the forehead hairline is lowered (world units), fading at the temples
    peak : the widow's peak, a V at the middle of the forehead, ``peak`` deep and 14 degrees wide
    ripple : amplitude of a wavering edge along the forehead
    returns : a function ``azimuth (N,) -> drop (N,)``, never negative
    """
    from hairsketch.core.bust import forehead_weight

    def drop(az):
        az = np.asarray(az, np.float64)
        fw = forehead_weight(az)
        v = fringe * fw + peak * np.clip(1.0 - az / 14.0, 0.0, 1.0)
        v = v + ripple * fw * (0.5 + 0.5 * np.sin(np.radians(az) * 11.0 + phase))
        return np.maximum(v, 0.0)

    return drop


def flyaway_offsets(
    rng: np.random.Generator, arc: np.ndarray, lengths: np.ndarray, fraction: float, reach: float, wind=None
) -> np.ndarray:
    """Offsets (S, K, 3) that lift a ``fraction`` of the strands off the hair sideways.

    A flyaway leaves its neighbours from about a third of its length and ends
    up to ``reach`` (world units) away at the tip, toward a random side with
    an upward tendency (or along ``wind``, a (3,) direction, when given).

    arc : (S, K) arc length from the root; lengths : (S,) strand lengths
    """
    s = arc.shape[0]
    pick = rng.random(s) < fraction
    d = rng.normal(size=(s, 3))
    d[:, 1] = np.abs(d[:, 1]) * 0.5
    if wind is not None:
        d = d + 2.0 * np.asarray(wind, np.float64)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    frac = np.clip(arc / np.maximum(lengths[:, None], 1e-9), 0.0, 1.0)
    amp = reach * rng.uniform(0.4, 1.0, s) * pick
    shape = smoothstep(0.3, 1.0, frac) ** 1.5
    return (amp[:, None] * shape)[..., None] * d[:, None, :]
