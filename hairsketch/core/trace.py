"""Sketch tracing from a dense 2D orientation map (paper §3.3, "2D Sketch Map").

Training sketches for S2ONet are traced on the dense orientation map, so that
they show only visible hair. :func:`trace_sketch` follows the paper:

1. **Seeds.** Stratified (jittered-grid) seed pixels over the mask, about
   ``TraceConfig.candidates`` of them, in random order.
2. **Walk.** From each seed, step to an 8-neighbour until no candidate is
   left. A neighbour is a candidate when it is inside the image and the mask,
   carries a direction, agrees with the current pixel's direction
   (``cos(p, p_n) >= rho``; rho = 0.5, i.e. within 60 degrees: the paper's
   "dot product below a threshold" read as a discrepancy below 60 degrees),
   and lies forward (``cos(offset, p) >= forward_cos``, 67.5 degrees, with the
   offset ``(du, dv)`` compared with the direction in pixel axes ``(x, -y)``).
   **Score**: the walker keeps a sub-pixel position ``x`` on the streamline;
   the ideal next point is ``q = x + p`` (unit ``p`` in pixel axes) and the
   chosen candidate is the one whose centre is nearest ``q`` (the paper's
   "most matching" pixel; a digital line, so a 20 degree flow gives a 20
   degree stroke, not a 0/45 degree staircase). ``x`` then becomes ``q``
   clamped into the chosen pixel. The walk stops when no candidate is left,
   at the mask boundary (the pixel holding ``q`` is outside the mask or the
   image: the walk does not slide along the border), when the chosen pixel was visited
   before, or after ``max_steps``. Each seed walks backward along ``-p``
   first, then forward along ``p`` (the two halves share the visited set),
   and the stroke is the reversed backward half plus the forward half, so it
   runs root to tip along the map.
3. **Smooth.** A few Laplacian passes with fixed ends; a vertex that the pass
   would move out of the mask keeps its previous position.
4. **Select** (the adaptive clustering of Wang et al. 2009, done greedily, as
   in evenly spaced streamlines): keep a distance field ``D`` to the strokes
   chosen so far; each candidate is split into runs of vertices with
   ``D >= spacing / 2``; the run with the largest ``sum(min(D, spacing) / spacing
   * segment length)`` is the next stroke, so each pick fills the largest
   empty region and no two strokes clump. Runs shorter than ``min_length``
   are never picked. With ``n_strokes`` set, the spacing starts at
   ``sqrt(mask area / n_strokes)`` and shrinks by sqrt(2) whenever no run is
   left before ``n_strokes`` are chosen.

Everything is vectorized over the walkers; one Python iteration per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from hairsketch.core.frame import FULL, IMAGE_SIZE, Box, View, world_to_pixel_dirs
from hairsketch.core.sketch import Sketch, mask_to_polygons
from hairsketch.core.strands import Strands

__all__ = ["TraceConfig", "trace_sketch", "trace_to_sketch", "random_selection_strokes"]

# 8-neighbour offsets (du, dv) in pixel axes, and their unit vectors
_OFF = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]], dtype=np.int64)
_OFF_UNIT = _OFF / np.linalg.norm(_OFF, axis=1, keepdims=True)
_HALF_CELL = 0.45  # the sub-pixel position stays this far inside its pixel


@dataclass(frozen=True)
class TraceConfig:
    """Sketch tracing settings (pixel units are those of the map)."""

    n_strokes: int | None = None
    """Target number of strokes; None: as many as ``spacing`` allows."""
    spacing: float = 10.0
    """Distance between neighbouring strokes in px (used when ``n_strokes`` is None)."""
    candidates: int = 256
    """About how many seeds are traced before selection."""
    rho: float = 0.5
    """Least cosine between the directions of neighbouring pixels on a walk (0.5: 60 degrees)."""
    forward_cos: float = float(np.cos(np.radians(67.5)))
    """Least cosine between a step's offset and the current direction."""
    max_steps: int = 160
    """Most steps of a walk in each direction from its seed."""
    min_length: float = 6.0
    """Shortest stroke kept, in px."""
    smooth_iterations: int = 4
    """Laplacian smoothing passes (weight 0.5) on each traced stroke."""
    max_strokes: int = 256
    """Upper bound on the number of strokes, whatever the spacing."""

    def __post_init__(self):
        if self.n_strokes is not None and not (isinstance(self.n_strokes, int) and self.n_strokes >= 0):
            raise ValueError(f"n_strokes must be None or a non-negative int, got {self.n_strokes!r}")
        if not self.spacing >= 1.0:
            raise ValueError(f"spacing must be at least 1 px, got {self.spacing!r}")
        if not (isinstance(self.candidates, int) and self.candidates >= 1):
            raise ValueError(f"candidates must be a positive int, got {self.candidates!r}")
        if not -1.0 <= self.rho <= 1.0 or not -1.0 <= self.forward_cos <= 1.0:
            raise ValueError("rho and forward_cos are cosines in [-1, 1]")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise ValueError(f"max_steps must be a positive int, got {self.max_steps!r}")
        if not self.min_length >= 0 or self.smooth_iterations < 0 or self.max_strokes < 0:
            raise ValueError("min_length, smooth_iterations and max_strokes must be non-negative")


def trace_sketch(
    orientation: np.ndarray,
    mask: np.ndarray,
    rng: np.random.Generator | int | None = None,
    config: TraceConfig = TraceConfig(),
) -> list[np.ndarray]:
    """Trace evenly spread root-to-tip strokes on a dense orientation map.

    orientation : (2, H, W) float, world (x right, y up) directions; need not be unit
    mask : (H, W) bool, where hair is
    rng : a Generator or a seed (the only source of randomness)
    returns : list of (m, 2) float64 pixel (u, v) polylines, root to tip, a
        vertex about every pixel (8-neighbour steps, smoothed), in selection
        order (the longest, emptiest-region strokes first); every vertex lies
        in a mask pixel (``mask[floor(v), floor(u)]``). Non-finite map values
        count as no direction.
    """
    o = np.nan_to_num(np.asarray(orientation, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    m = np.asarray(mask, dtype=bool)
    if o.ndim != 3 or o.shape[0] != 2 or m.shape != o.shape[1:]:
        raise ValueError(f"orientation must be (2, H, W) and mask (H, W); got {o.shape} and {m.shape}")
    rng = np.random.default_rng(rng)
    H, W = m.shape
    norm = np.hypot(o[0], o[1])
    valid = (m & (norm > 1e-6)).ravel()
    if not valid.any() or config.n_strokes == 0 or config.max_strokes == 0:
        return []
    safe = np.where(norm > 1e-6, norm, 1.0)
    dirs = world_to_pixel_dirs(np.stack([o[0] / safe, o[1] / safe], axis=-1)).reshape(-1, 2)
    seeds = _stratified_seeds(valid, (H, W), config.candidates, rng)
    pts, count = _trace_candidates(dirs, valid, (H, W), seeds, config)
    pts = _smooth(pts, count, valid, W, config.smooth_iterations)
    return _select(pts, count, valid, (H, W), config)


def trace_to_sketch(
    orientation: np.ndarray,
    mask: np.ndarray,
    view: View = View(),
    rng: np.random.Generator | int | None = None,
    config: TraceConfig = TraceConfig(),
    mask_polygons=None,
) -> Sketch:
    """A :class:`Sketch` of traced strokes; ``image_size`` is the map's ``(W, H)``.

    mask_polygons : the sketch's mask polygons; by default :func:`mask_to_polygons`
        of ``mask`` (one rectangle per pixel run), which rasterizes back to
        ``mask`` exactly at the map's size. Training code may simply keep using
        the binary ``mask`` array.
    """
    strokes = trace_sketch(orientation, mask, rng, config)
    m = np.asarray(mask, dtype=bool)
    polys = mask_to_polygons(m) if mask_polygons is None else tuple(mask_polygons)
    return Sketch((m.shape[1], m.shape[0]), view, polys, tuple(strokes))


def random_selection_strokes(
    strands_in_view: Strands,
    n: int,
    rng: np.random.Generator | int | None = None,
    box: Box = FULL,
    size: int = IMAGE_SIZE,
) -> list[np.ndarray]:
    """The ablation's "random selection" sketch: ``n`` random strands projected, visible or not.

    strands_in_view : strands already rotated into the view
    returns : list of (m, 2) float64 pixel polylines, root to tip; each chosen
        strand is clipped to the image ``[0, size)^2`` by keeping its runs of
        inside vertices with at least 2 vertices (so a strand that leaves and
        re-enters the image gives two strokes, and the part of a segment past
        the border is dropped)
    """
    rng = np.random.default_rng(rng)
    s = len(strands_in_view)
    if n <= 0 or s == 0:
        return []
    sub = strands_in_view.subset(rng.choice(s, size=min(int(n), s), replace=False))
    uv = box.world_to_pixel(sub.points, size)
    inside = np.all((uv >= 0) & (uv < size), axis=1)
    # a run breaks where a vertex is outside or a new strand starts
    start = np.zeros(len(uv), dtype=bool)
    start[sub.offsets[:-1]] = True
    run = np.cumsum(start | ~inside | np.concatenate([[False], ~inside[:-1]]))
    keep = np.flatnonzero(inside)
    if keep.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(run[keep])) + 1
    return [uv[k] for k in np.split(keep, cuts) if len(k) >= 2]


# -- internals ------------------------------------------------------------------
def _stratified_seeds(valid: np.ndarray, shape, n: int, rng: np.random.Generator) -> np.ndarray:
    """(K,) int pixel indices: one jittered point per grid cell of ~area/n px, those in the mask."""
    H, W = shape
    cell = max(np.sqrt(valid.sum() / n), 1.0)
    gu, gv = np.meshgrid(np.arange(0, W, cell), np.arange(0, H, cell))
    u = gu.ravel() + rng.random(gu.size) * cell
    v = gv.ravel() + rng.random(gv.size) * cell
    c, r = np.minimum(u.astype(np.int64), W - 1), np.minimum(v.astype(np.int64), H - 1)
    idx = r * W + c
    idx = idx[valid[idx]]
    if idx.size == 0:  # a sliver of a mask between grid points
        idx = rng.choice(np.flatnonzero(valid), size=min(n, int(valid.sum())), replace=False)
    idx = np.unique(idx)
    return idx[rng.permutation(idx.size)]


def _neighbours(dirs, valid, shape, cfg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel tables: neighbour index (HW, 8), and the candidates allowed forward / backward.

    A neighbour is allowed when it is in the image and the mask, its direction
    agrees with the pixel's (cosine >= rho), and its offset lies forward along
    ``+dir`` (forward table) or ``-dir`` (backward table).
    """
    H, W = shape
    r, c = np.divmod(np.arange(H * W), W)
    nu, nv = c[:, None] + _OFF[:, 0], r[:, None] + _OFF[:, 1]
    inside = (nu >= 0) & (nu < W) & (nv >= 0) & (nv < H)
    nbr = np.where(inside, nv * W + nu, 0)
    agree = inside & valid[nbr] & (np.einsum("pk,pmk->pm", dirs, dirs[nbr]) >= cfg.rho)
    ahead = dirs @ _OFF_UNIT.T
    return nbr, agree & (ahead >= cfg.forward_cos), agree & (-ahead >= cfg.forward_cos)


def _walk(dirs, valid, nbr, allowed, shape, seeds, visited, cfg) -> tuple[np.ndarray, np.ndarray]:
    """Walk all seeds in parallel along ``dirs`` (already signed), choosing from ``allowed``.

    returns : positions (K, max_steps + 1, 2) float64 sub-pixel points (index 0
        the seed centre), steps (K,) int64 number of steps taken
    """
    H, W = shape
    K = len(seeds)
    centres = np.stack([seeds % W, seeds // W], axis=1) + 0.5
    pos = np.zeros((K, cfg.max_steps + 1, 2))
    pos[:, 0] = centres
    x, cur = centres.copy(), seeds.copy()
    steps = np.zeros(K, dtype=np.int64)
    act = np.arange(K)
    ou, ov = _OFF[:, 0].astype(np.float64), _OFF[:, 1].astype(np.float64)
    cpos = np.stack(np.divmod(np.arange(H * W), W)[::-1], axis=1) + 0.5  # (HW, 2) pixel centres
    vflat = visited.reshape(-1)
    for step in range(1, cfg.max_steps + 1):
        c = cur[act]
        q = x[act] + dirs[c]
        qu, qv = q[:, 0], q[:, 1]
        inq = (qu >= 0) & (qu < W) & (qv >= 0) & (qv < H)
        qi = np.where(inq, qv.astype(np.int64) * W + qu.astype(np.int64), 0)
        inq &= valid[qi]  # the streamline leaves the mask: stop
        rel = q - cpos[c]  # q relative to the current centre
        dist = (ou - rel[:, :1]) ** 2 + (ov - rel[:, 1:]) ** 2
        dist[~allowed[c]] = np.inf
        best = np.argmin(dist, axis=1)
        nxt = nbr[c, best]
        go = inq & allowed[c, best]
        go[go] = ~vflat[act[go] * (H * W) + nxt[go]]
        act, nxt, q = act[go], nxt[go], q[go]
        if act.size == 0:
            break
        centre = cpos[nxt]
        x[act] = np.clip(q, centre - _HALF_CELL, centre + _HALF_CELL)
        cur[act] = nxt
        vflat[act * (H * W) + nxt] = True
        pos[act, step] = x[act]
        steps[act] = step
    return pos, steps


def _trace_candidates(dirs, valid, shape, seeds, cfg) -> tuple[np.ndarray, np.ndarray]:
    """Backward then forward walks joined root to tip: (K, L, 2) padded points, (K,) counts."""
    H, W = shape
    K = len(seeds)
    nbr, ahead, behind = _neighbours(dirs, valid, shape, cfg)
    visited = np.zeros((K, H * W), dtype=bool)
    visited[np.arange(K), seeds] = True
    back, nb = _walk(-dirs, valid, nbr, behind, shape, seeds, visited, cfg)
    fwd, nf = _walk(dirs, valid, nbr, ahead, shape, seeds, visited, cfg)
    L = int(nb.max() + nf.max() + 1)
    j = np.arange(L)[None, :]
    from_back = j < nb[:, None]
    ib = np.clip(nb[:, None] - j, 0, back.shape[1] - 1)
    jf = np.clip(j - nb[:, None], 0, fwd.shape[1] - 1)
    rows = np.arange(K)[:, None]
    pts = np.where(from_back[..., None], back[rows, ib], fwd[rows, jf])
    return pts, nb + nf + 1


def _smooth(pts, count, valid, W, iterations) -> np.ndarray:
    """Laplacian smoothing (weight 0.5) with fixed ends, never leaving the mask."""
    K, L, _ = pts.shape
    j = np.arange(L)[None, :]
    interior = ((j > 0) & (j < count[:, None] - 1))[..., None]
    p = pts
    for _ in range(iterations):
        new = p.copy()
        new[:, 1:-1] = 0.5 * p[:, 1:-1] + 0.25 * (p[:, :-2] + p[:, 2:])
        c = np.floor(new).astype(np.int64)
        inside = valid[np.clip(c[..., 1] * W + c[..., 0], 0, valid.size - 1)]
        p = np.where(interior & inside[..., None], new, p)
    return p


def _select(pts, count, valid, shape, cfg) -> list[np.ndarray]:
    """Greedy even-coverage selection of runs of the candidates (see the module docstring)."""
    H, W = shape
    K, L, _ = pts.shape
    inrow = np.arange(L)[None, :] < count[:, None]
    flat = pts[inrow]  # (N, 2) candidate vertices, row after row
    first = np.zeros(len(flat), dtype=bool)
    first[np.cumsum(count) - count] = True
    c = np.clip(np.floor(flat).astype(np.int64), 0, [W - 1, H - 1])
    pix = c[:, 1] * W + c[:, 0]
    seglen = np.zeros(len(flat))
    seglen[1:] = np.linalg.norm(np.diff(flat, axis=0), axis=1)
    seglen[first] = 0.0
    target = cfg.max_strokes if cfg.n_strokes is None else min(cfg.n_strokes, cfg.max_strokes)
    if cfg.n_strokes is None:
        s = cfg.spacing
    else:
        s = float(np.clip(np.sqrt(valid.sum() / max(target, 1)), 2.0, 64.0))
    reach = int(np.ceil(s)) + 1  # D only matters below s, which never grows
    dist = np.full((H, W), np.inf)
    out: list[np.ndarray] = []
    while len(out) < target:
        d = dist.ravel()[pix]
        ok = d >= 0.5 * s
        okprev = np.zeros_like(ok)
        okprev[1:] = ok[:-1]
        ell = seglen * (ok & okprev)
        run = np.cumsum(~ok | first)  # a run of ok vertices never spans two candidates
        length = np.bincount(run, weights=ell)
        score = np.bincount(run, weights=ell * np.minimum(d, s) / s)
        score[length < max(cfg.min_length, 1e-9)] = -1.0
        best = int(np.argmax(score))
        if score[best] < 0:
            if cfg.n_strokes is not None and s > 2.0:
                s /= np.sqrt(2.0)
                continue
            break
        sel = np.flatnonzero((run == best) & ok)
        out.append(flat[sel].copy())
        # fold the new stroke into the distance field, in a window around it
        r, cc = np.divmod(pix[sel], W)
        r0, r1 = max(r.min() - reach, 0), min(r.max() + reach + 1, H)
        c0, c1 = max(cc.min() - reach, 0), min(cc.max() + reach + 1, W)
        hit = np.ones((r1 - r0, c1 - c0), dtype=bool)
        hit[r - r0, cc - c0] = False
        win = dist[r0:r1, c0:c1]
        np.minimum(win, ndimage.distance_transform_edt(hit), out=win)
    return out
