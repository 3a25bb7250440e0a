"""Gathered styles: hair slicked along the head to a tie point, then a ponytail or a bun.

Every strand is one polyline in two parts: a *gather path* from its root to
its place in the tie (the head-hugging great-circle arc about the head
centre, shrink-wrapped onto the bust at a small clearance), then a *tail*
(interpolated from tail guides grown down from the tie) or a *coil* around a
torus-shaped bun. Strands keep their angular order around the tie, so they
never cross there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hairsketch.strands.styles import groom
from hairsketch.strands.styles.build import Curl, _curls, finish
from hairsketch.strands.styles.groom import Growth
from hairsketch.strands.styles.head import EX, HEAD_CENTER, sample_roots, smoothstep, surface_point

__all__ = ["Gather", "grow_gathered", "tie_point", "gather_paths"]


@dataclass(frozen=True)
class Gather:
    """A gathered style (world units, radians)."""

    kind: str
    """``"ponytail"`` or ``"bun"``."""
    tie_height: float
    """Elevation angle of the tie above the head centre's horizontal plane (on the back)."""
    tie_radius: float = 0.012
    """Radius of the bundle where it is tied."""
    clearance: float = 0.003
    """How far the slicked hair lies above the bust."""
    tail_length: tuple[float, float] = (0.2, 0.3)
    """Ponytail: range of the tail length per strand."""
    tail_flare: float = 2.0
    """Ponytail: the bundle widens to ``(1 + flare) * tie_radius`` below the tie."""
    tail_growth: Growth = field(default_factory=lambda: Growth(0.08, 0.04, 0.05, 1.0, 0.05, 1.0, 0.0))
    bun_radius: float = 0.025
    """Bun: the torus' major radius."""
    bun_thickness: float = 0.015
    """Bun: the torus' minor radius."""
    bun_turns: float = 2.0
    """Bun: turns around the tube per turn around the ring."""
    n_clumps: int = 60
    clump: tuple[float, float] = (0.3, 0.6)
    curl: Curl = field(default_factory=Curl)
    frizz: float = 0.001
    taper: float = 0.6


#: Slicked paths are lifted to pass above this height around the ears.
EAR_TOP = 1.79


def tie_point(bust, elevation: float, lift: float) -> tuple[np.ndarray, np.ndarray]:
    """The tie on the back of the head at ``elevation`` (radians), ``lift`` above the surface.

    returns : point (3,) float64, outward normal (3,) float64
    """
    d = np.array([0.0, np.sin(elevation), -np.cos(elevation)])
    s = surface_point(bust, d)[0]
    n = np.asarray(bust.sdf_gradient(s[None]), np.float64)[0]
    return s + lift * n, n


def _frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e1 = EX - np.dot(EX, n) * n
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def gather_paths(bust, roots: np.ndarray, targets: np.ndarray, n_points: int, clearance: float) -> np.ndarray:
    """Head-hugging paths from each root to its target, shrink-wrapped onto the bust.

    Each path is two great-circle arcs about the head centre through a waypoint:
    the midpoint of the direct arc, or for roots low on the side of the head a
    point above and behind the ear, so that slicked hair passes above the ears.

    roots, targets : (S, 3); returns (S, n_points, 3) float64; the last point is the target
    """
    roots = np.asarray(roots, np.float64)
    targets = np.asarray(targets, np.float64)
    n1 = n_points // 2 + 1
    mid = _arcs(roots, targets, 3)[:, 1]
    side = np.where(roots[:, 0] >= 0, 1.0, -1.0)
    ear = np.column_stack([side * 0.075, np.full(len(roots), EAR_TOP), np.full(len(roots), -0.035)])
    low = (np.abs(roots[:, 0]) > 0.055) & (roots[:, 1] < EAR_TOP) & (roots[:, 2] > -0.07)
    way = np.where(low[:, None], ear, mid)
    p = np.concatenate([_arcs(roots, way, n1), _arcs(way, targets, n_points - n1 + 1)[:, 1:]], axis=1)
    # shrink-wrap onto the clearance surface, releasing toward the tie
    u = np.linspace(0.0, 1.0, n_points)
    hold = (1.0 - smoothstep(0.8, 1.0, u)) * smoothstep(0.0, 0.15, u)
    flat = p.reshape(-1, 3)
    wrap = np.broadcast_to(hold, p.shape[:2]).ravel()
    for _ in range(3):
        dist = bust.sdf(flat)
        g = bust.sdf_gradient(flat)
        flat = flat - (wrap * (dist - clearance))[:, None] * g
    p = flat.reshape(p.shape)
    p[:, 0], p[:, -1] = roots, targets
    return p


def _arcs(start: np.ndarray, end: np.ndarray, n_points: int) -> np.ndarray:
    """(S, n_points, 3) great-circle arcs about the head centre, radius interpolated linearly."""
    r0 = np.asarray(start, np.float64) - HEAD_CENTER
    r1 = np.asarray(end, np.float64) - HEAD_CENTER
    l0, l1 = np.linalg.norm(r0, axis=1), np.linalg.norm(r1, axis=1)
    a, b = r0 / l0[:, None], r1 / l1[:, None]
    ang = np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))[:, None, None]
    u = np.linspace(0.0, 1.0, n_points)[None, :, None]
    sin = np.maximum(np.sin(ang), 1e-9)
    d = (np.sin((1 - u) * ang) * a[:, None] + np.sin(u * ang) * b[:, None]) / sin
    d /= np.linalg.norm(d, axis=2, keepdims=True)
    return HEAD_CENTER + d * ((1 - u) * l0[:, None, None] + u * l1[:, None, None])


def _angle_about(points: np.ndarray, centre: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    v = np.asarray(points, np.float64) - centre
    return np.arctan2(v @ e2, v @ e1)


def grow_gathered(bust, g: Gather, rng: np.random.Generator, n_strands: int, n_vertices: int):
    """Grow a ponytail or a bun; returns (S, n_vertices, 3) float64 and (S, 3) root normals."""
    seed = int(rng.integers(0, 2**31 - 1))
    roots, normals, _ = sample_roots(bust, n_strands, seed, g.taper)
    lift = g.clearance + (g.bun_thickness if g.kind == "bun" else g.tie_radius)
    tie, n_t = tie_point(bust, g.tie_height, lift)
    e1, e2 = _frame(n_t)
    phi = _angle_about(roots, tie, e1, e2)
    n_gather = max(n_vertices // 2, 8)
    if g.kind == "ponytail":
        rho = g.tie_radius * np.sqrt(rng.uniform(0.0, 1.0, n_strands))
        disk = rho[:, None] * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        path = gather_paths(bust, roots, tie + disk, n_gather, g.clearance)
        rest = _tail(bust, g, rng, tie, n_t, disk, n_vertices)
    else:
        centre = tie
        entry = centre + g.bun_radius * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        entry = entry - 0.8 * g.bun_thickness * n_t
        path = gather_paths(bust, roots, entry, n_gather, g.clearance)
        rest = _coil(g, rng, centre, n_t, e1, e2, phi, n_vertices)
    full = np.concatenate([path, rest[:, 1:]], axis=1)
    seg = np.linalg.norm(np.diff(full, axis=1), axis=2).sum(1)
    curves = groom.resample_prefix(full, seg, n_vertices)
    arc = np.concatenate(
        [np.zeros((n_strands, 1)), np.cumsum(np.linalg.norm(np.diff(curves, axis=1), axis=2), 1)], 1
    )
    frac = arc / np.maximum(arc[:, -1:], 1e-9)
    amp = g.frizz * rng.lognormal(0.0, 0.35, size=n_strands)
    curves = curves + groom.frizz_offsets(rng, arc, frac**2, amp)
    return finish(bust, curves, roots, np.full(n_strands, g.clearance), arc), normals


def _tail(bust, g: Gather, rng, tie, n_t, disk, n_vertices):
    """Tail strands hanging from the tie, interpolated from guides grown from the tie's disk."""
    n_guides = 48
    e1, e2 = _frame(n_t)
    ang = rng.uniform(0, 2 * np.pi, n_guides)
    rad = g.tie_radius * np.sqrt(rng.uniform(0, 1, n_guides))
    g_disk = rad[:, None] * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
    g_len = np.full(n_guides, g.tail_length[1])
    out_dir = np.tile(n_t, (n_guides, 1))
    guides = groom.grow_chains(
        bust, tie + g_disk, out_dir, out_dir, g_len, np.full(n_guides, 0.012), g.tail_growth, 48
    )
    idx, w = groom.neighbour_weights(disk, np.zeros(len(disk), int), g_disk, np.zeros(n_guides, int), k=3)
    k = n_vertices
    length = rng.uniform(*g.tail_length, size=len(disk))
    t = np.linspace(0.0, 1.0, k)[None, :] * (length / g.tail_length[1])[:, None]
    base = groom.blend_curves(guides, idx, w, t)
    delta = disk - np.einsum("sk,skj->sj", w, g_disk[idx])
    flare = 1.0 + g.tail_flare * smoothstep(0.0, 0.06, t * g.tail_length[1])
    flare *= 1.0 - 0.5 * smoothstep(0.5, 1.0, t)
    p = base + delta[:, None] * flare[..., None]
    # clumps inside the tail
    n_c = min(g.n_clumps, len(disk))
    centres = np.sort(rng.choice(len(disk), n_c, replace=False))
    cnb, _ = groom.neighbour_weights(disk, np.zeros(len(disk), int), disk[centres], np.zeros(n_c, int), k=1)
    clump_of = cnb[:, 0]
    cs = centres[clump_of]
    strength = rng.uniform(*g.clump, size=n_c)[clump_of][:, None] * t
    p = p + (p[cs] - p) * strength[..., None]
    arc = t * g.tail_length[1]
    if g.curl.amplitude[1] > 0:
        p = p + _curls(
            guides,
            idx,
            w,
            np.zeros_like(disk),
            centres,
            clump_of,
            np.tile(n_t, (len(disk), 1)),
            t,
            arc,
            g.curl,
            rng,
        )
    return p


def _coil(g: Gather, rng, centre, n_t, e1, e2, phi, n_vertices):
    """Strands wound around a torus: along the ring and around its tube."""
    s = len(phi)
    k = n_vertices
    ring = rng.uniform(0.6, 1.4, s) * 2 * np.pi  # how far each strand travels around the ring
    u = np.linspace(0.0, 1.0, k)[None, :]
    turn = np.where(rng.random(s) < 0.5, -1.0, 1.0)[:, None]
    ph = phi[:, None] + turn * ring[:, None] * u
    psi = -0.5 * np.pi + g.bun_turns * ring[:, None] * u
    rho = g.bun_thickness * np.sqrt(rng.uniform(0.15, 1.0, s))[:, None] * smoothstep(0.0, 0.1, u) + (
        0.8 * g.bun_thickness * (1 - smoothstep(0.0, 0.1, u))
    )
    radial = np.cos(ph)[..., None] * e1 + np.sin(ph)[..., None] * e2
    return (
        centre + (g.bun_radius + rho * np.cos(psi))[..., None] * radial + (rho * np.sin(psi))[..., None] * n_t
    )
