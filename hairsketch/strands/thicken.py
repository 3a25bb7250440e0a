"""Thin locks made solid: strands for the cells a few strands cross (beyond paper §4.3).

The first pass grows one strand per scalp root; the second covers the valid
cells no strand reached. Neither looks at how *many* strands cross a cell: a
sheet of hair fed by few roots' streamlines (the locks in front of the
shoulders, a fringe's edge) is reached by one or two strands and shows them
one by one, as strings, where the hair should read as a lock.

``thicken(vol, strands, roots, collider, config)`` returns new strands only.
For each valid cell crossed by ``c < thin`` distinct strands, each of those
strands is cloned ``ceil((thin - c) / c)`` times (a strand's count is the
largest over its cells, at most ``thin - 1``; at most ``max_new`` clones in
all, drawn at random). A clone is its strand moved to another scalp root
among the ``k`` nearest its own (within ``radius`` cells) and displaced by an
offset that blends in arc length, over the first ``ramp`` cells, from the
root's move to a lateral offset drawn uniformly in the cell's cube
(``± spread / 2`` cells each axis) and then stays: a parallel strand beside
its original. It ends at its first vertex past the ramp that leaves the hair
(in an invalid cell, or where the trilinear field's length falls below ``end``,
a half: the clone of an edge strand does not stand out of the volume), and is dropped when
shorter than the growth's ``min_length``. Displaced vertices that come too
close to the bust are pushed out, as the second pass's connections are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.raster import distinct_counts
from hairsketch.core.strands import Strands
from hairsketch.strands.second_pass import nth_true, settle

__all__ = ["ThickenConfig", "crossings", "thicken"]


@dataclass(frozen=True)
class ThickenConfig:
    """How thin locks are made solid (module doc)."""

    thin: int = 8
    """A valid cell fewer than this many distinct strands cross is thin..."""
    least: int = 2
    """...when at least this many do (a cell one strand crosses may hold a stray, not a lock)."""
    max_new: int = 3000
    """Most clones in all."""
    spread: float = 0.5
    """Width (cells) of the cube the clones' lateral offsets are drawn from."""
    ramp: float = 3.0
    """Arc length (cells) over which a clone's offset blends from its root's move to its own."""
    radius: float = 4.0
    """A clone's root is a scalp root within this distance (cells) of its strand's root..."""
    k: int = 8
    """...among the ``k`` nearest."""
    end: float = 0.5
    """Past its ramp a clone ends where the trilinear field's length falls below this (or its cell is
    invalid)."""

    def __post_init__(self):
        if self.thin < 1 or self.max_new < 0 or self.k < 1:
            raise ValueError("thicken: thin and k must be >= 1, max_new >= 0")
        for name in ("spread", "ramp", "radius", "end"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"thicken {name} must be a finite number >= 0, got {v!r}")


def crossings(strand_of: np.ndarray, cells: np.ndarray, n: int) -> np.ndarray:
    """strand_of, cells : (N,) each vertex's strand and flat cell -> (n,) int64 how many
    distinct strands have a vertex in each cell."""
    return distinct_counts(np.asarray(strand_of, np.int64) * n + np.asarray(cells, np.int64), n)


def _clone_counts(
    strands: Strands, cells: np.ndarray, valid: np.ndarray, n: int, thin: int, least: int
) -> np.ndarray:
    """(S,) how many clones each strand gets (module doc)."""
    sid = strands.strand_index
    crossed = crossings(sid, cells, n)
    c = crossed[cells]
    few = valid[cells] & (c < thin) & (c >= max(least, 1))
    need = np.zeros(len(strands), np.int64)
    if few.any():
        want = -(-(thin - c[few]) // c[few])  # ceil((thin - c) / c)
        np.maximum.at(need, sid[few], want)
    return np.minimum(need, thin - 1)


def thicken(
    vol,
    strands: Strands,
    roots: np.ndarray,
    collider,
    config: ThickenConfig,
    step: float,
    min_length: float,
    seed,
) -> Strands:
    """Clones of the strands that cross thin cells (module doc): new strands only.

    vol : the growth :class:`~hairsketch.strands.growth_volume.Volume`; strands : all grown so
    far, each from a scalp root; roots (R, 3) : the scalp roots; collider : pushes points out of
    the bust (or None); step, min_length : the growth's (cells)
    """
    if len(strands) == 0 or config.max_new == 0:
        return Strands.empty()
    cell = vol.box.cell
    pts = strands.points
    cells = vol.padded_cells(np.ascontiguousarray(pts.T))
    valid = vol.valid_padded
    need = _clone_counts(strands, cells, valid, valid.size, config.thin, config.least)
    src = np.repeat(np.arange(len(strands)), need)
    rng = np.random.default_rng([int(seed), 8807])
    if src.size > config.max_new:
        src = np.sort(rng.choice(src, size=config.max_new, replace=False))
    if src.size == 0:
        return Strands.empty()
    # a new root among the k nearest its strand's own, spread over the clones
    own = strands.roots[src].astype(np.float64)
    k = min(config.k + 1, len(roots))
    dist, nbr = cKDTree(roots).query(own, k=k)
    dist, nbr = dist.reshape(len(src), k), nbr.reshape(len(src), k)
    ok = (dist > 1e-9) & (dist <= config.radius * cell)
    n_ok = ok.sum(1)
    keep = n_ok > 0
    src, own, ok, nbr, n_ok = src[keep], own[keep], ok[keep], nbr[keep], n_ok[keep]
    pick = rng.integers(0, np.maximum(n_ok, 1))
    root = roots[nbr[np.arange(len(src)), nth_true(ok, pick)]]
    lateral = rng.uniform(-0.5, 0.5, (len(src), 3)) * config.spread * cell
    # the clones' vertices: their strand's, offset by the blend
    counts = strands.counts[src]
    owner = np.repeat(np.arange(len(src)), counts)
    first = np.repeat(strands.offsets[src], counts)
    local = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    p = pts[first + local].astype(np.float64)
    arc = strands.arclength[first + local].astype(np.float64)
    t = np.minimum(arc / max(config.ramp * cell, 1e-12), 1.0)[:, None]
    p = p + (1.0 - t) * (root - own)[owner] + t * lateral[owner]
    # each clone ends at its first vertex past the ramp outside the hair: in an invalid cell, or
    # where the trilinear field falls below ``end`` (a half: about the cells' boundary, and the
    # middle of the levels at which the strands themselves end, ``GrowthConfig.end_level``)
    f, near = vol.sample(np.ascontiguousarray(p.T, dtype=np.float32))
    out = (t[:, 0] >= 1.0) & (~valid[near] | (np.einsum("cn,cn->n", f[:3], f[:3]) < config.end**2))
    bad = np.full(len(src), np.iinfo(np.int64).max)
    np.minimum.at(bad, owner[out], local[out])
    n_keep = np.minimum(counts, bad)
    n_keep[n_keep < int(np.ceil(min_length / step)) + 1] = 0
    rows = local < n_keep[owner]
    if not rows.any():
        return Strands.empty()
    n_keep = n_keep[n_keep > 0]
    clones = Strands(p[rows].astype(np.float32), np.concatenate([[0], np.cumsum(n_keep)]))
    guided = local[rows] > 0  # displaced vertices, not the roots
    return settle(vol, collider, clones, guided, 1.5 * step * cell)
