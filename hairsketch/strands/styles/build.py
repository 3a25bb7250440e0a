"""The groom pipeline: guides, then interpolated strands with clumps, curls, frizz and a haircut.

A family turns its sampled parameters into a :class:`Recipe`; :func:`grow_style`
runs the recipe on a bust:

1. sample guide roots and strand roots on the scalp (strand density tapers at
   the hairline);
2. grow the guides as follow-the-leader chains (:func:`groom.grow_chains`);
3. give each strand a smooth base curve blended from its nearest guides of the
   same region, carrying its root offset;
4. cut it where it first crosses the haircut surface (the *hem*), with a
   ragged edge and per-strand tip variation;
5. pull it toward its clump's centre strand, more toward the tip;
6. add the clump's wave or helical curl and the strand's frizz;
7. push it out of the bust and return ``(S, n_vertices, 3)`` vertices.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hairsketch.strands.styles import groom
from hairsketch.strands.styles.drape import drape_push, flyaway_offsets
from hairsketch.strands.styles.groom import Growth
from hairsketch.strands.styles.head import (
    face_push,
    face_shield,
    farthest_points,
    sample_roots,
    shoulder_push,
    smoothstep,
)

__all__ = ["Recipe", "Curl", "grow_style", "guide_setup", "finish"]

Fn = Callable[[np.ndarray], np.ndarray]
#: The face shield leaves the first part of a strand alone (short hair at the sideburns).
SHIELD_FROM = 0.03


@dataclass(frozen=True)
class Curl:
    """Per-clump wave/curl parameter ranges; each clump draws its own values."""

    amplitude: tuple[float, float] = (0.0, 0.0)
    """Displacement radius (world units)."""
    period: tuple[float, float] = (0.08, 0.12)
    """Arc length of one full wave or turn."""
    roundness: tuple[float, float] = (0.0, 0.0)
    """0 a planar wave, 1 a circular helix."""
    start: tuple[float, float] = (0.03, 0.06)
    """Arc length from the root where the curl begins to grow in."""
    ramp: float = 0.05
    """Arc length over which it reaches full amplitude."""
    tilt: float = 0.35
    """Spread (radians) of the wave plane about the in-sheet direction."""


@dataclass(frozen=True)
class Recipe:
    """Everything the pipeline needs to grow one hairstyle (world units, radians)."""

    length: Fn
    """roots (n, 3) -> (n,) centreline length of the guide, before the haircut."""
    comb: Callable[[np.ndarray, np.ndarray], np.ndarray]
    """roots, normals (n, 3) -> (n, 3) combing direction (world)."""
    lift: Fn
    """roots -> (n,) angle of the first segment above the scalp's tangent plane."""
    growth: Growth | Callable[[np.ndarray], Growth] = field(default_factory=Growth)
    """The growth, or roots -> Growth with per-guide (n,) arrays."""
    clearance_scale: Fn | None = None
    """roots -> (n,) factor on the extra top clearance (``volume``)."""
    region: Fn | None = None
    """roots -> (n,) int labels; strands only blend guides of their own label."""
    hem: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    """points, roots (n, 3) -> (n,) > 0 above the haircut surface, < 0 below it (per vertex,
    with the root of the vertex's strand)."""
    min_length: float = 0.008
    """The haircut never leaves a strand shorter than this."""
    hem_jitter: float = 0.006
    """Standard deviation of the haircut height per strand (ragged ends)."""
    tip_jitter: float = 0.08
    """Each strand keeps a fraction in [1 - tip_jitter, 1] of its length."""
    offset: float = 0.004
    """Clearance of the hair above the bust."""
    volume: float = 0.008
    """Extra clearance for roots at the top, so upper hair lies over lower hair."""
    n_guides: int = 300
    n_clumps: int = 150
    clump: tuple[float, float] = (0.2, 0.5)
    """Range of the clump strength (how far strands pull to the centre at the tip)."""
    clump_power: float = 1.0
    """Falloff of clumping along the strand: strength * fraction ** power."""
    curl: Curl = field(default_factory=Curl)
    frizz: float = 0.0015
    """Frizz amplitude at the tip (world units)."""
    flyaway: float = 0.02
    """Fraction of strands with four times the frizz."""
    taper: float = 0.6
    """Density at the hairline falls to 1 - taper of the interior density."""
    n_steps: int = 64
    """Segments per guide chain."""
    face_side: Fn | None = None
    """roots -> (n,) +-1, the way each guide leaves the face (default: the side its root is on)."""
    max_spread: float = 0.035
    """Guides (or a clump centre) farther apart than this along the strand are not blended."""
    drape_front: float = 0.3
    """0 drapes all long hair behind the shoulders, 1 drapes the side hair in front."""
    face_guard: Fn | None = None
    """roots -> (n,) strength of the push that keeps hair out of the face (default 1)."""
    drape: Fn | None = None
    """roots -> (n,) +-1, the lock's way over the shoulders (front / back; ``drape.drape_rule``);
    None keeps the ``drape_front`` rule and the old shoulder push."""
    steer: Callable[[np.ndarray, int], np.ndarray] | None = None
    """Extra steering of the guides, ``(points (G, 3), step) -> (G, 3)`` (a tuck, the wind)."""
    hairline: Callable[[np.ndarray], np.ndarray] | None = None
    """azimuth degrees -> drop of the hairline (``drape.hairline_drop``); None: the scalp rule."""
    root_offset: float = 0.0
    """Roots sit a uniform random 0..root_offset above the scalp, along its normal."""
    flyaways: tuple[float, float] = (0.0, 0.0)
    """(fraction, reach): strands lifted off the hair toward the tip (``drape.flyaway_offsets``)."""
    wind: tuple[float, float, float] | None = None
    """The wind direction flyaways follow, or None."""


def guide_setup(recipe: Recipe, roots: np.ndarray, normals: np.ndarray):
    """Per-guide length, first direction, combing direction and clearance."""
    roots = np.asarray(roots, np.float64)
    normals = np.asarray(normals, np.float64)
    lengths = np.maximum(np.asarray(recipe.length(roots), np.float64), 1e-4)
    comb = groom._unit(np.asarray(recipe.comb(roots, normals), np.float64))
    tang = comb - np.sum(comb * normals, axis=1, keepdims=True) * normals
    # where the combing is nearly along the normal, fall back to "down the head"
    down = (
        np.array([0.0, -1.0, -0.3])
        - np.sum(np.array([0.0, -1.0, -0.3]) * normals, 1, keepdims=True) * normals
    )
    weak = np.clip(0.5 - np.linalg.norm(tang, axis=1, keepdims=True), 0.0, 0.5)
    tang = groom._unit(tang + weak * groom._unit(down))
    lift = np.asarray(recipe.lift(roots), np.float64)[:, None]
    first = groom._unit(np.cos(lift) * tang + np.sin(lift) * normals)
    layer = smoothstep(1.64, 1.887, roots[:, 1])
    if recipe.clearance_scale is not None:
        layer = layer * recipe.clearance_scale(roots)
    clearance = recipe.offset + recipe.volume * layer
    return lengths, first, comb, clearance


def grow_style(bust, recipe: Recipe, rng: np.random.Generator, n_strands: int, n_vertices: int):
    """Grow one style; returns (S, n_vertices, 3) float64 vertices and (S, 3) root normals."""
    seeds = rng.integers(0, 2**31 - 1, size=2)
    s_roots, s_normals, _ = sample_roots(bust, n_strands, int(seeds[1]), recipe.taper, drop=recipe.hairline)
    if recipe.root_offset > 0:
        lift = rng.uniform(0.0, recipe.root_offset, size=len(s_roots))
        s_roots = (s_roots + s_normals * lift[:, None].astype(np.float32)).astype(np.float32)
    gi = farthest_points(s_roots, recipe.n_guides, int(seeds[0]))
    g_roots, g_normals = s_roots[gi], s_normals[gi]
    lengths, first, comb, clearance = guide_setup(recipe, g_roots, g_normals)
    fw = np.ones(len(g_roots)) if recipe.face_guard is None else recipe.face_guard(g_roots)
    if recipe.face_side is not None:
        sx = np.asarray(recipe.face_side(g_roots.astype(np.float64)), np.float64)
    else:
        sx = np.where(g_roots[:, 0] >= 0, 1.0, -1.0)
    z_front = 0.03 - 0.08 * recipe.drape_front

    def drapes_front(r):
        return (r[:, 2] > z_front) & (np.abs(r[:, 0]) > 0.03)

    if recipe.drape is None:
        front = np.where(drapes_front(g_roots), 1.0, -1.0)
        shoulders = shoulder_push
    else:
        front = np.asarray(recipe.drape(g_roots.astype(np.float64)), np.float64)
        shoulders = drape_push

        def drapes_front(r):  # the labels follow the lock's drape
            return np.asarray(recipe.drape(np.asarray(r, np.float64))) > 0

    extra = recipe.steer or (lambda p, k: 0.0)
    growth = recipe.growth(g_roots.astype(np.float64)) if callable(recipe.growth) else recipe.growth
    guides = groom.grow_chains(
        bust,
        g_roots,
        first,
        comb,
        lengths,
        clearance,
        growth,
        recipe.n_steps,
        offset_ramp=_ramp(clearance),
        steer=lambda p, k: face_push(p, fw, sx) + shoulders(p, front) + extra(p, k),
        shield=lambda p, k: face_shield(
            p, sx, (fw > 0.5) & ((k + 1) * lengths / recipe.n_steps > SHIELD_FROM)
        ),
    )
    region = recipe.region or (lambda r: np.zeros(len(r), np.int64))
    g_lab = 2 * region(g_roots.astype(np.float64)) + drapes_front(g_roots)
    s_lab = 2 * region(s_roots.astype(np.float64)) + drapes_front(s_roots)
    idx, w = groom.neighbour_weights(s_roots, s_lab, g_roots, g_lab, k=3)
    # where neighbouring guides part ways (around the neck, at a part), follow the nearest only
    w = np.where(groom.spread_from_first(guides, idx) > recipe.max_spread, 0.0, w)
    w /= w.sum(1, keepdims=True)
    strand_len = np.sum(w * lengths[idx], axis=1)
    strand_off = np.sum(w * clearance[idx], axis=1)
    delta = s_roots - np.einsum("sk,skj->sj", w, g_roots[idx].astype(np.float64))

    # the haircut, found on the coarse base curves
    m = recipe.n_steps
    tc = np.broadcast_to(np.linspace(0.0, 1.0, m + 1), (len(s_roots), m + 1))
    t_end = np.ones(len(s_roots))
    if recipe.hem is not None:
        coarse = groom.blend_curves(guides, idx, w, tc) + delta[:, None]
        lift_y = rng.normal(0.0, recipe.hem_jitter, size=len(s_roots))
        owner = np.repeat(s_roots.astype(np.float64), m + 1, axis=0)
        vals = recipe.hem(coarse.reshape(-1, 3), owner).reshape(coarse.shape[:2]) + lift_y[:, None]
        allowed = tc * strand_len[:, None] >= recipe.min_length
        t_end = groom.first_crossing(vals, allowed) / m
    t_end = t_end * rng.uniform(1.0 - recipe.tip_jitter, 1.0, size=len(s_roots))
    t_end = np.maximum(t_end, np.minimum(recipe.min_length / strand_len, 1.0))

    t = np.linspace(0.0, 1.0, n_vertices)[None, :] * t_end[:, None]
    base = groom.blend_curves(guides, idx, w, t) + delta[:, None]

    # clumps: centres are random strands of the same region
    n_c = int(min(max(recipe.n_clumps, 1), len(s_roots)))
    centers = np.sort(rng.choice(len(s_roots), n_c, replace=False))
    cnb, _ = groom.neighbour_weights(s_roots, s_lab, s_roots[centers], s_lab[centers], k=1)
    clump_of = cnb[:, 0]
    cs = centers[clump_of]
    centre = groom.blend_curves(guides, idx[cs], w[cs], t) + delta[cs][:, None]
    strength = rng.uniform(*recipe.clump, size=n_c)[clump_of]
    gap = np.linalg.norm(centre - base, axis=2).max(1) - np.linalg.norm(centre[:, 0] - base[:, 0], axis=1)
    strength = np.where(gap > recipe.max_spread, 0.0, strength)
    # hair converges over its length: short hair cannot reach a far clump centre
    apart = np.linalg.norm(centre[:, 0] - base[:, 0], axis=1)
    strength = strength * np.minimum(1.0, 0.3 * strand_len / np.maximum(apart, 1e-9))
    pull = strength[:, None] * t**recipe.clump_power
    p = base + (centre - base) * pull[..., None]

    # per-clump waves and curls, in frames along the clump centre
    arc = t * strand_len[cs][:, None]
    c = recipe.curl
    if c.amplitude[1] > 0:
        p += _curls(guides, idx, w, delta, centers, clump_of, s_normals, t, arc, c, rng)

    # frizz, growing toward the tip; a few flyaways
    amp = recipe.frizz * rng.lognormal(0.0, 0.35, size=len(s_roots))
    amp *= np.where(rng.random(len(s_roots)) < recipe.flyaway, 4.0, 1.0)
    frac = np.linspace(0.0, 1.0, n_vertices)[None, :] * np.ones((len(s_roots), 1))
    p += groom.frizz_offsets(rng, t * strand_len[:, None], frac, amp)
    if recipe.flyaways[0] > 0:
        p += flyaway_offsets(rng, t * strand_len[:, None], t_end * strand_len, *recipe.flyaways, recipe.wind)
    near = idx[:, 0]
    own = t * strand_len[:, None]
    active = (fw[near] > 0.5)[:, None] & (own > SHIELD_FROM)
    p = face_shield(p.reshape(-1, 3), np.repeat(sx[near], n_vertices), active.ravel()).reshape(p.shape)
    return finish(bust, p, s_roots, strand_off, own), s_normals


def _ramp(clearance: np.ndarray) -> np.ndarray:
    """Arc length over which a chain rises to its clearance: gentle, so roots do not stand up."""
    return np.maximum(0.02, 5.0 * np.asarray(clearance, np.float64))


def finish(bust, curves: np.ndarray, roots: np.ndarray, clearance: np.ndarray, arc: np.ndarray):
    """Pin roots and push every vertex out of the bust (clearance ramped in from the root).

    curves : (S, K, 3); roots : (S, 3); clearance : (S,); arc : (S, K)
    """
    p = np.array(curves, np.float64, copy=True)
    x = np.clip(arc / _ramp(clearance)[:, None], 0.0, 1.0)
    off = clearance[:, None] * x * x * (3.0 - 2.0 * x)
    flat = groom.project_out(bust, p[:, 1:].reshape(-1, 3), off[:, 1:].ravel(), iters=8)
    p[:, 1:] = flat.reshape(p[:, 1:].shape)
    p[:, 0] = roots
    return p


def _curls(guides, idx, w, delta, centers, clump_of, s_normals, t, arc, c: Curl, rng):
    n_c = len(centers)
    k = t.shape[1]
    tf = np.broadcast_to(np.linspace(0.0, 1.0, k), (n_c, k))
    ccurve = groom.blend_curves(guides, idx[centers], w[centers], tf) + delta[centers][:, None]
    n0 = np.asarray(s_normals, np.float64)[centers]
    t0 = groom._unit(ccurve[:, 1] - ccurve[:, 0])
    side = np.cross(t0, n0)
    _, nrm, bin_ = groom.rmf_frames(ccurve, side)
    # the frame at each strand vertex's fraction along its clump centre
    j = np.clip(np.rint(t * (k - 1)).astype(np.int64), 0, k - 1)
    row = clump_of[:, None]
    u, v = nrm[row, j], bin_[row, j]
    draw = lambda rg: rng.uniform(*rg, size=n_c)[clump_of]  # noqa: E731
    amp = draw(c.amplitude) * rng.uniform(0.8, 1.2, size=len(clump_of))
    period = draw(c.period) * np.where(rng.random(n_c) < 0.5, -1.0, 1.0)[clump_of]
    phase = rng.uniform(0, 2 * np.pi, n_c)[clump_of] + rng.normal(0, 0.25, len(clump_of))
    rnd = draw(c.roundness)
    tilt = rng.normal(0.0, c.tilt, n_c)[clump_of]
    start = draw(c.start)
    ramp = np.full(len(clump_of), c.ramp)
    return groom.curl_offsets(u, v, arc, amp, period, phase, rnd, tilt, start, ramp)
