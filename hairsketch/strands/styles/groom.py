"""Strand-growing kernels: guides, interpolation, clumps, curls, frizz, collision, clipping.

Every kernel is a pure function on numpy arrays, vectorized over strands; the
only Python loops run over the vertices of a chain (follow-the-leader growth,
rotation-minimizing frames) or over a handful of regions.

A *bust* is any object with ``sdf(points (N, 3)) -> (N,)`` (negative inside)
and ``sdf_gradient(points (N, 3)) -> (N, 3)`` (outward unit normals).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.frame import FULL, Box
from hairsketch.core.strands import Strands

__all__ = [
    "Growth",
    "project_out",
    "grow_chains",
    "sample_curves",
    "neighbour_weights",
    "blend_curves",
    "spread_from_first",
    "rmf_frames",
    "curl_offsets",
    "frizz_offsets",
    "first_crossing",
    "clip_to_box",
    "resample_prefix",
]

GRAVITY = np.array([0.0, -1.0, 0.0])


@dataclass(frozen=True)
class Growth:
    """How a chain grows: stiffness, combing and gravity along its length (world units).

    Each field is a float or a (G,) array with one value per chain.
    """

    persistence_root: float = 0.08
    """Persistence length at the root: the distance over which a direction is kept."""
    persistence_tip: float = 0.03
    """Persistence length far from the root."""
    persistence_decay: float = 0.05
    """Arc length over which persistence falls from root to tip value."""
    comb: float = 1.0
    """Weight of the combing direction in a segment's target direction."""
    comb_decay: float = 0.08
    """Arc length over which the combing weight falls by 1/e."""
    gravity: float = 0.6
    """Weight of -y in a segment's target direction."""
    hug: float = 1.0
    """1 projects the combing direction onto the head's tangent plane, 0 keeps it as is."""
    press: float = 0.0
    """Pull back toward the head (down to the clearance) where the surface faces up: the
    weight of the hair above holds the upper layers on the head instead of flaring out."""


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def project_out(bust, points: np.ndarray, offset, iters: int = 3) -> np.ndarray:
    """Move points closer than ``offset`` to the bust out along the SDF gradient.

    points : (N, 3) float64
    offset : float or (N,) float, wanted clearance (0 = on the surface)
    returns : (N, 3) float64
    """
    p = np.array(points, dtype=np.float64, copy=True).reshape(-1, 3)
    off = np.broadcast_to(np.asarray(offset, np.float64), (len(p),))
    idx = np.arange(len(p))
    for _ in range(iters):
        if idx.size == 0:
            break
        d = bust.sdf(p[idx])
        bad = d < off[idx]
        idx, d = idx[bad], d[bad]
        if idx.size == 0:
            break
        p[idx] += (off[idx] - d)[:, None] * bust.sdf_gradient(p[idx])
    return p


def grow_chains(
    bust,
    roots: np.ndarray,
    first_dirs: np.ndarray,
    comb_dirs: np.ndarray,
    lengths: np.ndarray,
    offsets: np.ndarray,
    growth: Growth,
    n_steps: int = 64,
    offset_ramp=0.02,
    steer=None,
    shield=None,
) -> np.ndarray:
    """Follow-the-leader growth of all chains together, segment by segment.

    Each new direction blends the previous one (persistence, higher near the
    root) with a target made of the combing direction (fading with arc
    length) and gravity. Each new vertex is pushed out of the bust to keep
    ``offsets`` clearance (ramped in over ``offset_ramp``, float or (G,), from the root), and
    the segment length is restored, so every chain has equal segments.
    ``steer(points (G, 3), k)``, when given, adds a (G, 3) term to the target
    (spatial fields such as keeping hair out of the face); ``shield(points (G, 3), k)``,
    when given, is a hard constraint applied with the bust projection.

    roots, first_dirs, comb_dirs : (G, 3) float; lengths, offsets : (G,) float
    returns : (G, n_steps + 1, 3) float64 vertices, root first
    """
    roots = np.asarray(roots, np.float64)
    g = len(roots)
    h = np.asarray(lengths, np.float64) / n_steps
    comb = _unit(np.asarray(comb_dirs, np.float64))
    d = _unit(np.asarray(first_dirs, np.float64))
    out = np.empty((g, n_steps + 1, 3))
    out[:, 0] = p = roots
    n = bust.sdf_gradient(p)
    hug = np.broadcast_to(np.asarray(growth.hug, np.float64), (g,))[:, None]
    gravity = np.broadcast_to(np.asarray(growth.gravity, np.float64), (g,))[:, None]
    press = np.broadcast_to(np.asarray(growth.press, np.float64), (g,))
    above = np.zeros(g)  # clearance beyond the wanted one at the current vertex
    for k in range(n_steps):
        s = k * h
        pers = growth.persistence_tip + (growth.persistence_root - growth.persistence_tip) * np.exp(
            -s / growth.persistence_decay
        )
        beta = np.exp(-h / pers)[:, None]
        c = comb - hug * np.sum(comb * n, axis=1, keepdims=True) * n
        wc = (growth.comb * np.exp(-s / growth.comb_decay))[:, None]
        target = wc * c + gravity * GRAVITY
        facing_up = np.clip(2.0 * n[:, 1], 0.0, 1.0)
        pull = press * facing_up * np.clip(above / 0.01, 0.0, 1.0)
        target = target - pull[:, None] * n
        if steer is not None:
            target = target + steer(p, k)
        d = _unit(beta * d + (1.0 - beta) * _unit(target))
        q = p + h[:, None] * d
        # one projection step per segment (the strands get a full projection later);
        # the gradient there also serves as the next step's head normal
        ramp = np.clip((s + h) / np.maximum(offset_ramp, 1e-9), 0.0, 1.0)
        want = offsets * ramp * ramp * (3.0 - 2.0 * ramp)
        dist = bust.sdf(q)
        n = bust.sdf_gradient(q)
        q = q + np.maximum(want - dist, 0.0)[:, None] * n
        if shield is not None:
            q = shield(q, k)
        above = np.maximum(dist - want, 0.0)
        d = _unit(q - p)
        p = p + h[:, None] * d
        out[:, k + 1] = p
    return out


def sample_curves(curves: np.ndarray, index: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of chosen curves at fractions of their vertex range, extrapolating past the tip.

    curves : (C, M, 3) equal-segment chains
    index : (S,) int, the curve of each row
    t : (S, K) float, fraction along the curve (1 = tip; > 1 continues straight)
    returns : (S, K, 3) float64
    """
    m = curves.shape[1] - 1
    x = np.asarray(t, np.float64) * m
    i0 = np.clip(np.floor(x).astype(np.int64), 0, m - 1)
    f = (x - i0)[..., None]
    row = np.asarray(index)[:, None]
    a, b = curves[row, i0], curves[row, i0 + 1]
    return a + (b - a) * f


def neighbour_weights(
    points: np.ndarray, labels: np.ndarray, sites: np.ndarray, site_labels: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest sites of each point with the same label, and blend weights.

    points : (S, 3); labels : (S,) int; sites : (G, 3); site_labels : (G,) int
    returns : index (S, k) int64 into sites, weights (S, k) float64 summing to 1.
    Points whose label has no site fall back to all sites.
    """
    s = len(points)
    idx = np.zeros((s, k), np.int64)
    dist = np.zeros((s, k))
    for lab in np.unique(labels):
        rows = np.nonzero(labels == lab)[0]
        cand = np.nonzero(site_labels == lab)[0]
        if cand.size == 0:
            cand = np.arange(len(sites))
        kk = min(k, cand.size)
        dd, ii = cKDTree(sites[cand]).query(points[rows], k=kk)
        dd, ii = dd.reshape(len(rows), kk), ii.reshape(len(rows), kk)
        if kk < k:  # repeat the farthest, with zero weight below
            ii = np.concatenate([ii, np.repeat(ii[:, -1:], k - kk, 1)], 1)
            dd = np.concatenate([dd, np.full((len(rows), k - kk), np.inf)], 1)
        idx[rows], dist[rows] = cand[ii], dd
    scale = np.maximum(dist[:, :1], 1e-6)
    w = np.exp(-((dist / (scale * 2.0 + 1e-3)) ** 2))
    w = np.where(np.isfinite(dist), w, 0.0)
    return idx, w / w.sum(1, keepdims=True)


def spread_from_first(curves: np.ndarray, index: np.ndarray, samples: int = 9) -> np.ndarray:
    """How far each neighbouring curve strays from the first (nearest), beyond their root distance.

    curves : (C, M, 3); index : (S, k) int
    returns : (S, k) float64, max over sample points; column 0 is 0
    """
    m = curves.shape[1]
    cols = np.unique(np.linspace(0, m - 1, samples).round().astype(np.int64))
    pts = curves[:, cols][index]  # (S, k, T, 3)
    d = np.linalg.norm(pts - pts[:, :1], axis=3)
    return d.max(2) - d[:, :, 0]


def blend_curves(curves: np.ndarray, index: np.ndarray, weights: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Weighted sum of neighbouring curves at fractions ``t``.

    curves : (C, M, 3); index, weights : (S, k); t : (S, K)
    returns : (S, K, 3) float64
    """
    out = np.zeros(t.shape + (3,))
    for j in range(index.shape[1]):
        out += weights[:, j, None, None] * sample_curves(curves, index[:, j], t)
    return out


def rmf_frames(curves: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation-minimizing frames along curves (double reflection, Wang et al. 2008).

    curves : (C, M, 3); up : (C, 3), a hint for the first normal (made perpendicular)
    returns : tangents, normals, binormals, each (C, M, 3) float64
    """
    c, m, _ = curves.shape
    seg = np.diff(curves, axis=1)
    tan = np.empty_like(curves)
    tan[:, :-1] = seg
    tan[:, -1] = seg[:, -1]
    tan = _unit(tan)
    r = up - np.sum(up * tan[:, 0], axis=1, keepdims=True) * tan[:, 0]
    bad = np.linalg.norm(r, axis=1) < 1e-6
    alt = np.cross(tan[:, 0], np.array([1.0, 0.0, 0.0]))
    r[bad] = alt[bad]
    r = _unit(r)
    # everything but the normal's own reflections at once, component-major (contiguous per step)
    v1 = np.ascontiguousarray(seg.transpose(1, 2, 0))  # (M - 1, 3, C)
    t0 = tan[:, :-1].transpose(1, 2, 0)
    a1 = 2.0 / ((v1 * v1).sum(1) + 1e-30)  # (M - 1, C)
    t_l = t0 - (a1 * (v1 * t0).sum(1))[:, None] * v1
    v2 = tan[:, 1:].transpose(1, 2, 0) - t_l
    a2 = 2.0 / ((v2 * v2).sum(1) + 1e-30)
    out = np.empty((m, 3, c))
    out[0] = r = np.ascontiguousarray(r.T)
    for i in range(m - 1):
        x, y = v1[i], v2[i]
        r = r - (a1[i] * (x[0] * r[0] + x[1] * r[1] + x[2] * r[2])) * x
        r = r - (a2[i] * (y[0] * r[0] + y[1] * r[1] + y[2] * r[2])) * y
        r = r / np.maximum(np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1e-12)
        out[i + 1] = r
    nrm = np.ascontiguousarray(out.transpose(2, 0, 1))
    return tan, nrm, np.cross(tan, nrm)


def curl_offsets(
    normals: np.ndarray,
    binormals: np.ndarray,
    arc: np.ndarray,
    amplitude: np.ndarray,
    period: np.ndarray,
    phase: np.ndarray,
    roundness: np.ndarray,
    tilt: np.ndarray,
    start: np.ndarray,
    ramp: np.ndarray,
) -> np.ndarray:
    """Wave (roundness 0) to helical curl (roundness 1) displacements in a frame.

    The displacement is ``A(s) (cos(th) u + roundness sin(th) v)`` with
    ``th = 2 pi s / period + phase``, where ``(u, v)`` is the frame turned by
    ``tilt`` about the tangent, and ``A`` ramps from 0 at ``start`` to
    ``amplitude`` over ``ramp`` (smoothstep). A negative period is a
    left-handed curl.

    normals, binormals : (S, K, 3); arc : (S, K) arc length from the root
    amplitude, period, phase, roundness, tilt, start, ramp : (S,)
    returns : (S, K, 3) float64
    """
    col = lambda a: np.asarray(a, np.float64)[:, None]  # noqa: E731
    u = np.cos(col(tilt))[..., None] * normals + np.sin(col(tilt))[..., None] * binormals
    v = np.cross(np.cross(normals, binormals), u)
    x = np.clip((arc - col(start)) / np.maximum(col(ramp), 1e-9), 0.0, 1.0)
    a = col(amplitude) * x * x * (3.0 - 2.0 * x)
    th = 2.0 * np.pi * arc / col(period) + col(phase)
    return a[..., None] * (np.cos(th)[..., None] * u + col(roundness)[..., None] * np.sin(th)[..., None] * v)


def frizz_offsets(
    rng: np.random.Generator, arc: np.ndarray, frac: np.ndarray, amplitude: np.ndarray, n_waves: int = 3
) -> np.ndarray:
    """Smooth random wiggles that grow toward the tip (``amplitude * frac**2``).

    arc, frac : (S, K) arc length and root-to-tip fraction; amplitude : (S,)
    returns : (S, K, 3) float64
    """
    s = arc.shape[0]
    freq = rng.uniform(20.0, 90.0, size=(s, 1, n_waves, 1))
    ph = rng.uniform(0.0, 2.0 * np.pi, size=(s, 1, n_waves, 3))
    amp = rng.normal(size=(s, 1, n_waves, 3)) / np.sqrt(n_waves)
    w = (amp * np.sin(freq * arc[:, :, None, None] + ph)).sum(2)
    return (np.asarray(amplitude)[:, None] * frac**2)[..., None] * w


def first_crossing(values: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Fractional vertex index where ``values`` first turns negative (where allowed).

    values : (S, K) float, positive means keep; allowed : (S, K) bool
    returns : (S,) float64 in [0, K - 1]; K - 1 where it never crosses
    """
    s, k = values.shape
    neg = (values < 0) & allowed
    neg[:, 0] = False
    has = neg.any(1)
    j = np.where(has, np.argmax(neg, axis=1), k - 1)
    prev = np.maximum(j - 1, 0)
    rows = np.arange(s)
    a, b = values[rows, prev], values[rows, j]
    f = np.where(has & (a > b), a / np.where(a > b, a - b, 1.0), 1.0)
    return np.where(has, prev + np.clip(f, 0.0, 1.0), k - 1.0)


def resample_prefix(curves: np.ndarray, end: np.ndarray, n: int) -> np.ndarray:
    """Resample each polyline's prefix of arc length ``end`` to ``n`` equal-arc vertices.

    curves : (S, K, 3); end : (S,) arc length to keep (clamped to the length)
    returns : (S, n, 3) float64
    """
    s, k, _ = curves.shape
    seg = np.linalg.norm(np.diff(curves, axis=1), axis=2)
    cum = np.concatenate([np.zeros((s, 1)), np.cumsum(seg, axis=1)], axis=1)
    end = np.minimum(np.asarray(end, np.float64), cum[:, -1])
    target = np.linspace(0.0, 1.0, n)[None, :] * end[:, None]
    big = cum[:, -1].max() + 1.0
    rows = np.arange(s)[:, None]
    key = (cum + rows * big).ravel()
    j = np.searchsorted(key, (target + rows * big).ravel(), side="right").reshape(s, n) - 1
    j = np.clip(j - rows * k, 0, k - 2)
    c0 = np.take_along_axis(cum, j, 1)
    c1 = np.take_along_axis(cum, j + 1, 1)
    f = np.clip((target - c0) / np.maximum(c1 - c0, 1e-15), 0.0, 1.0)[..., None]
    a, b = curves[rows, j], curves[rows, j + 1]
    return a + (b - a) * f


def clip_to_box(
    curves: np.ndarray, colors: np.ndarray | None = None, box: Box = FULL, margin: float = 1e-5
) -> Strands:
    """Cut every strand where it first leaves the box, ending it on the boundary.

    curves : (S, K, 3) float, roots inside the box; colors : (S, 3) or None
    returns : Strands with at most K vertices per strand, all inside ``box``
    """
    p = np.asarray(curves, np.float64)
    s, k, _ = p.shape
    lo, hi = box.lo + margin, box.hi - margin
    inside = np.all((p >= lo) & (p <= hi), axis=2)
    inside[:, 0] = True
    out = ~inside
    has = out.any(1)
    first = np.where(has, np.argmax(out, axis=1), k)
    count = np.where(has, first + 1, k)
    rows = np.nonzero(has)[0]
    if rows.size:
        a, b = p[rows, first[rows] - 1], p[rows, first[rows]]
        step = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            t_hi = np.where(b > hi, (hi - a) / step, np.inf)
            t_lo = np.where(b < lo, (lo - a) / step, np.inf)
        t = np.clip(np.minimum(t_hi, t_lo).min(1), 0.0, 1.0)
        p[rows, first[rows]] = np.clip(a + step * t[:, None], lo, hi)
    keep = np.arange(k)[None, :] < count[:, None]
    pts = p[keep].astype(np.float32)
    pts = np.clip(pts, (box.lo + margin).astype(np.float32), (box.hi - margin).astype(np.float32))
    offsets = np.concatenate([[0], np.cumsum(count)]).astype(np.int64)
    return Strands(pts, offsets, colors)
