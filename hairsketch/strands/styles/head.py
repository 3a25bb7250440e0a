"""Head-relative coordinates, combing directions and root sampling for the style families.

Angles are measured about :data:`HEAD_CENTER` in the canonical frame:
*azimuth* ``atan2(x, z)`` is 0 at the face (+z), +pi/2 at the bust's left
ear (+x) and +-pi at the back; *elevation* is the angle above the horizontal
plane through the centre (pi/2 at the top of the head).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "HEAD_CENTER",
    "smoothstep",
    "head_angles",
    "part_comb",
    "crown_comb",
    "surface_point",
    "face_push",
    "shoulder_push",
    "face_shield",
    "FACE_X",
    "hairline_weight",
    "sample_roots",
    "farthest_points",
]

#: The middle of the skull in the canonical frame (between the ears, eye height + a little).
HEAD_CENTER = np.array([0.0, 1.775, -0.01])
#: The crown (whorl), where unstyled hair radiates from.
CROWN = np.array([0.0, 1.865, -0.07])

EX, EY, EZ = np.eye(3)


def smoothstep(e0: float, e1: float, x) -> np.ndarray:
    """0 below ``e0``, 1 above ``e1``, a cubic in between (e0 > e1 reverses it)."""
    t = np.clip((np.asarray(x, np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def head_angles(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth and elevation (radians) of points (N, 3) about the head centre."""
    v = np.asarray(points, np.float64) - HEAD_CENTER
    az = np.arctan2(v[:, 0], v[:, 2])
    el = np.arcsin(np.clip(v[:, 1] / np.maximum(np.linalg.norm(v, axis=1), 1e-12), -1, 1))
    return az, el


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def part_comb(roots: np.ndarray, part_x: float, width: float = 0.005, back: float = 0.6) -> np.ndarray:
    """Combing away from a part line at ``x = part_x`` on top, and down the back behind the crown.

    Hair ahead of the crown goes sideways away from the part and a little
    back; behind the crown it goes back and down.

    roots : (N, 3); returns (N, 3) unit world directions (not yet tangent)
    """
    r = np.asarray(roots, np.float64)
    off = r[:, 0] - part_x
    side = (np.where(off >= 0, 1.0, -1.0) * (0.6 + 0.4 * smoothstep(0.0, width, np.abs(off))))[:, None] * EX
    behind = smoothstep(0.0, -0.09, r[:, 2])[:, None]
    temple = smoothstep(0.03, 0.07, np.abs(r[:, 0]))[:, None]
    front = (1 - behind) * (side - 0.3 * EZ - 0.4 * temple * EY)
    return _unit(front + behind * (back * (-EZ) - 0.3 * EY + 0.15 * side))


def crown_comb(roots: np.ndarray, crown: np.ndarray = CROWN, down: float = 0.3) -> np.ndarray:
    """Hair radiating from the crown whorl, with a bias toward -y: unstyled short hair."""
    v = np.asarray(roots, np.float64) - crown
    v[:, 1] *= 0.3
    return _unit(_unit(v) - down * EY)


def face_push(points: np.ndarray, weight, side=None) -> np.ndarray:
    """Steering (N, 3) that moves hair in front of the face sideways and back.

    The zone covers the face from brow to chin, ahead of the ears; ``weight``
    (scalar or (N,)) scales the push (0 for fringe hair meant to cover the brow);
    ``side`` (N,) +-1 is the way each chain leaves the face (default: the side it is on).
    """
    p = np.asarray(points, np.float64)
    zone = (
        smoothstep(0.0, 0.05, p[:, 2])
        * smoothstep(0.088, 0.062, np.abs(p[:, 0]))
        * smoothstep(1.55, 1.61, p[:, 1])
        * smoothstep(1.88, 1.83, p[:, 1])
    )
    sx = np.where(p[:, 0] >= 0, 1.0, -1.0) if side is None else np.asarray(side, np.float64)
    w = np.broadcast_to(np.asarray(weight, np.float64), zone.shape) * zone
    return w[:, None] * (5.0 * sx[:, None] * EX - 1.0 * EZ)


#: Half-width of the face; hair in front of it (see :func:`face_shield`) is moved out to here.
FACE_X = 0.07


def face_shield(points: np.ndarray, side: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Move points that hang in front of the face out to its side (the hard guard behind
    :func:`face_push`): brow to chin, ahead of z = 0.03, within ``FACE_X`` of the midline.

    points : (N, 3); side : (N,) +-1, the side to move to; active : (N,) bool
    returns : (N, 3) float64
    """
    p = np.array(points, np.float64, copy=True)
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    inside = active & (np.abs(x) < FACE_X) & (y > 1.6) & (y < 1.8) & (z > 0.03)
    p[inside, 0] = side[inside] * FACE_X
    return p


def shoulder_push(points: np.ndarray, front) -> np.ndarray:
    """Steering (N, 3) that drapes hair over the front (``front`` +1) or the back (-1) of the shoulders.

    Without it, long hair that lands on a shoulder slides out sideways like a skirt.
    """
    p = np.asarray(points, np.float64)
    zone = smoothstep(1.33, 1.4, p[:, 1]) * smoothstep(1.56, 1.5, p[:, 1])
    zone = zone * smoothstep(0.04, 0.07, np.abs(p[:, 0])) * smoothstep(0.28, 0.24, np.abs(p[:, 0]))
    zone = zone * smoothstep(-0.12, -0.08, p[:, 2]) * smoothstep(0.08, 0.05, p[:, 2])
    inward = -np.sign(p[:, 0])[:, None] * EX
    return zone[:, None] * (1.0 * np.asarray(front, np.float64)[:, None] * EZ + 0.6 * inward)


def surface_point(bust, direction: np.ndarray, center: np.ndarray = HEAD_CENTER) -> np.ndarray:
    """The bust surface point hit by the ray from ``center`` along ``direction`` (bisection).

    direction : (3,) or (N, 3); returns (N, 3) float64
    """
    d = _unit(np.atleast_2d(np.asarray(direction, np.float64)))
    lo = np.zeros(len(d))
    hi = np.full(len(d), 0.4)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        inside = bust.sdf(center + d * mid[:, None]) < 0
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    return center + d * hi[:, None]


def hairline_weight(points: np.ndarray, k: int = 40) -> np.ndarray:
    """How far inside the scalp patch each of many uniform roots lies, 0 (edge) to 1.

    The centroid of a root's ``k`` nearest roots sits on the root in the
    interior and is pulled inward at the hairline; the pull, relative to the
    neighbourhood radius, measures closeness to the edge.

    points : (N, 3) roots, N much larger than k; returns (N,) float64
    """
    p = np.asarray(points, np.float64)
    dist, idx = cKDTree(p).query(p, k=k + 1)
    pull = np.linalg.norm(p[idx[:, 1:]].mean(1) - p, axis=1) / np.maximum(dist[:, -1], 1e-12)
    # the pull is near 0 inside a blue-noise patch and about 0.45 on a straight edge
    return smoothstep(0.4, 0.06, pull)


#: Distinct root layouts drawn on the scalp; styles reuse them.
ROOT_LAYOUTS = 16


def sample_roots(bust, n: int, seed: int, taper: float, oversample: float = 1.4, drop=None):
    """Scalp roots with density tapering to ``1 - taper`` of the interior at the hairline.

    drop : None (the bust's scalp rule), or ``azimuth degrees (N,) -> (N,)`` how far the
        hairline is lowered there (at most ``MAX_HAIRLINE_DROP``; see ``bust.scalp_mask``)
    returns : roots (n, 3) float32, normals (n, 3) float32, and the (n,) hairline weight
    """
    if n <= 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros(0)
    m = int(np.ceil(n * oversample)) if taper > 0 else n
    # a few blue-noise layouts serve every style (the bust caches them); the
    # taper below still picks a different subset per seed
    if drop is None:
        roots, normals = bust.scalp_roots(m, seed % ROOT_LAYOUTS)
    else:
        # one layout over the lowest hairline allowed, cut to this style's hairline
        from hairsketch.core.bust import MAX_HAIRLINE_DROP, scalp_mask

        roots, normals = bust.scalp_roots(
            int(np.ceil(1.15 * max(m, n))), seed % ROOT_LAYOUTS, MAX_HAIRLINE_DROP
        )
        keep = scalp_mask(roots, lambda az: np.minimum(drop(az), MAX_HAIRLINE_DROP))
        roots, normals = roots[keep], normals[keep]
        if taper <= 0:
            roots, normals = roots[:n], normals[:n]
    roots, normals = np.asarray(roots, np.float32), np.asarray(normals, np.float32)
    w = hairline_weight(roots) if len(roots) > 20 else np.ones(len(roots))
    if taper > 0:
        rng = np.random.default_rng(seed)
        accept = (1.0 - taper) + taper * w
        # weighted choice without replacement: the n smallest exponential keys
        key = rng.exponential(size=len(roots)) / np.maximum(accept, 1e-6)
        pick = np.sort(np.argsort(key, kind="stable")[:n])
        roots, normals, w = roots[pick], normals[pick], w[pick]
    return roots, normals, w


def farthest_points(points: np.ndarray, n: int, seed: int) -> np.ndarray:
    """Indices (n,) of a farthest-point subset of points (N, 3), starting from a random one.

    Spreads guides evenly and reaches the edges of the patch (the hairline).
    """
    p = np.asarray(points, np.float64)
    n = min(int(n), len(p))
    pick = np.empty(n, np.int64)
    pick[0] = np.random.default_rng(seed).integers(len(p))
    d = np.linalg.norm(p - p[pick[0]], axis=1)
    for i in range(1, n):
        pick[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(p - p[pick[i]], axis=1))
    return pick
