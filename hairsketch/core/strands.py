"""The strand container: packed vertices plus offsets, colors (per strand or per vertex) and widths.

Colors come in one array, ``colors``, whose row count says what it holds:
(S, 3) one color per strand, or (N, 3) one color per vertex (a root-to-tip
gradient, a texture). When ``N == S`` every strand has one vertex and the two
readings coincide, so the rule is never ambiguous. ``vertex_colors`` (N, 3) and
``strand_colors`` (S, 3) give either form whatever is stored; the operations
below (subset, truncated, resampled, concatenate, with_points) carry
per-vertex colors along. Code that builds a new ``Strands`` with a different
vertex count must not pass ``colors`` blindly: pass
``vertex_colors[source_vertex]`` or ``strand_colors[source_strand]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hairsketch.core.frame import FULL, Box, View

__all__ = ["Strands", "DEFAULT_COLOR", "DEFAULT_WIDTH", "carry_looks", "resample_spacing", "splice"]

#: A neutral dark-brown hair color, linear RGB in [0, 1] (medium brown).
DEFAULT_COLOR = (0.085, 0.05, 0.028)
#: Strand width in world units (about 0.1 mm at 0.82 m per unit).
DEFAULT_WIDTH = 1.2e-4


class Strands:
    """Polyline strands, root to tip, stored packed.

    points : (N, 3) float32, all vertices, strand after strand
    offsets : (S + 1,) int64, strand ``i`` is ``points[offsets[i]:offsets[i + 1]]``
    colors : (S, 3) per strand or (N, 3) per vertex, float32 linear RGB in [0, 1]
    widths : (S,) float32 world units

    Arrays are read-only; operations return new containers. Derived values
    (lengths, tangents) are cached.
    """

    __slots__ = ("points", "offsets", "colors", "widths", "_cache")

    def __init__(self, points, offsets, colors=None, widths=None):
        points = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
        offsets = np.ascontiguousarray(offsets, dtype=np.int64).reshape(-1)
        if offsets.size == 0 or offsets[0] != 0 or offsets[-1] != len(points):
            raise ValueError("offsets must start at 0 and end at the number of points")
        if np.any(np.diff(offsets) < 1):
            raise ValueError("every strand needs at least one vertex")
        n = offsets.size - 1
        if colors is not None and np.ndim(colors) == 2 and len(colors) == len(points) != n:
            colors = _per_strand(colors, len(points), 3, DEFAULT_COLOR, "colors")  # per vertex
        else:
            colors = _per_strand(colors, n, 3, DEFAULT_COLOR, "colors")
        widths = _per_strand(widths, n, None, DEFAULT_WIDTH, "widths")
        for a in (points, offsets, colors, widths):
            a.flags.writeable = False
        self.points, self.offsets, self.colors, self.widths = points, offsets, colors, widths
        self._cache: dict = {}

    # -- construction ------------------------------------------------------
    @classmethod
    def from_list(cls, polylines: Sequence[np.ndarray], colors=None, widths=None) -> Strands:
        """From a list of (n_i, 3) arrays."""
        polylines = [np.asarray(p, dtype=np.float32).reshape(-1, 3) for p in polylines]
        counts = np.array([len(p) for p in polylines], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        pts = np.concatenate(polylines) if polylines else np.zeros((0, 3), np.float32)
        return cls(pts, offsets, colors, widths)

    @classmethod
    def from_array(cls, array: np.ndarray, colors=None, widths=None) -> Strands:
        """From a dense (S, n, 3) array of equal-length strands."""
        a = np.asarray(array, dtype=np.float32)
        if a.ndim != 3 or a.shape[2] != 3:
            raise ValueError(f"expected (S, n, 3), got {a.shape}")
        s, n, _ = a.shape
        return cls(a.reshape(-1, 3), np.arange(s + 1, dtype=np.int64) * n, colors, widths)

    @classmethod
    def empty(cls) -> Strands:
        return cls(np.zeros((0, 3), np.float32), np.zeros(1, np.int64))

    # -- sizes and access --------------------------------------------------
    def __len__(self) -> int:
        return self.offsets.size - 1

    @property
    def n_strands(self) -> int:
        return self.offsets.size - 1

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def counts(self) -> np.ndarray:
        """(S,) int64 vertices per strand."""
        return self._cached("counts", lambda: np.diff(self.offsets))

    @property
    def strand_index(self) -> np.ndarray:
        """(N,) int64 owning strand of each vertex."""
        return self._cached("strand_index", lambda: np.repeat(np.arange(len(self)), self.counts))

    @property
    def roots(self) -> np.ndarray:
        """(S, 3) float32 first vertex of each strand."""
        return self.points[self.offsets[:-1]]

    @property
    def tips(self) -> np.ndarray:
        return self.points[self.offsets[1:] - 1]

    def strand(self, i: int) -> np.ndarray:
        """(n_i, 3) vertices of strand ``i`` (a read-only view)."""
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    def __iter__(self):
        for i in range(len(self)):
            yield self.strand(i)

    def __repr__(self) -> str:
        return f"Strands({len(self)} strands, {self.n_points} points)"

    # -- colors ----------------------------------------------------------------
    @property
    def per_vertex_colors(self) -> bool:
        """``colors`` holds one row per vertex (and some strand has more than one vertex)."""
        return len(self.colors) != len(self)

    @property
    def vertex_colors(self) -> np.ndarray:
        """(N, 3) float32 color of every vertex (strand colors repeated when per strand)."""
        if self.per_vertex_colors:
            return self.colors
        return self._cached("vertex_colors", lambda: np.repeat(self.colors, self.counts, axis=0))

    @property
    def strand_colors(self) -> np.ndarray:
        """(S, 3) float32 color of every strand (the mean along it when per vertex)."""
        if not self.per_vertex_colors:
            return self.colors

        def make():
            total = np.add.reduceat(self.colors.astype(np.float64), self.offsets[:-1], axis=0)
            return (total / self.counts[:, None]).astype(np.float32)

        return self._cached("strand_colors", make)

    def _vertex_color_rows(self, rows: np.ndarray, strands: np.ndarray) -> np.ndarray:
        """Colors for a new container made of vertices ``rows`` of strands ``strands``."""
        return self.colors[rows] if self.per_vertex_colors else self.colors[strands]

    # -- derived geometry --------------------------------------------------
    @property
    def segment_mask(self) -> np.ndarray:
        """(N - 1,) bool: ``points[k] -> points[k + 1]`` lies inside one strand."""

        def make():
            m = np.ones(max(self.n_points - 1, 0), dtype=bool)
            ends = self.offsets[1:-1] - 1
            m[ends[ends < m.size]] = False
            return m

        return self._cached("segment_mask", make)

    @property
    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Start and end points ``(M, 3)`` of every segment inside a strand."""

        def make():
            m = self.segment_mask
            return self.points[:-1][m], self.points[1:][m]

        return self._cached("segments", make)

    @property
    def segment_lengths(self) -> np.ndarray:
        """(N - 1,) float64 length of ``points[k] -> points[k + 1]``, 0 across strands."""

        def make():
            d = np.diff(self.points.astype(np.float64), axis=0)
            return np.linalg.norm(d, axis=1) * self.segment_mask

        return self._cached("segment_lengths", make)

    @property
    def lengths(self) -> np.ndarray:
        """(S,) float64 arc length of each strand."""

        def make():
            cs = np.concatenate([[0.0], np.cumsum(self.segment_lengths)])
            return cs[self.offsets[1:] - 1] - cs[self.offsets[:-1]]

        return self._cached("lengths", make)

    @property
    def arclength(self) -> np.ndarray:
        """(N,) float64 arc length from the strand's root to each vertex."""

        def make():
            cs = np.concatenate([[0.0], np.cumsum(self.segment_lengths)])
            return cs - np.repeat(cs[self.offsets[:-1]], self.counts)

        return self._cached("arclength", make)

    @property
    def tangents(self) -> np.ndarray:
        """(N, 3) float32 unit root-to-tip tangent at each vertex (central differences).

        End vertices use their one neighbour; single-vertex strands get zero.
        """

        def make():
            p = self.points.astype(np.float64)
            n = len(p)
            nxt = np.minimum(np.arange(n) + 1, np.repeat(self.offsets[1:] - 1, self.counts))
            prv = np.maximum(np.arange(n) - 1, np.repeat(self.offsets[:-1], self.counts))
            t = p[nxt] - p[prv]
            norm = np.linalg.norm(t, axis=1, keepdims=True)
            return (t / np.where(norm > 0, norm, 1.0)).astype(np.float32)

        return self._cached("tangents", make)

    @property
    def curvature(self) -> np.ndarray:
        """(N,) float64 discrete curvature (turning angle / mean segment length); 0 at ends."""

        def make():
            p = self.points.astype(np.float64)
            k = np.zeros(len(p))
            if len(p) < 3:
                return k
            a, b = p[1:-1] - p[:-2], p[2:] - p[1:-1]
            interior = self.segment_mask[:-1] & self.segment_mask[1:]
            la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
            ok = interior & (la > 0) & (lb > 0)
            cosang = np.einsum("ij,ij->i", a, b) / np.where(ok, la * lb, 1.0)
            ang = np.arccos(np.clip(cosang, -1.0, 1.0))
            k[1:-1] = np.where(ok, ang / np.where(ok, 0.5 * (la + lb), 1.0), 0.0)
            return k

        return self._cached("curvature", make)

    def bounds(self) -> np.ndarray:
        """(2, 3) float32 min and max corner; zeros when empty."""
        if self.n_points == 0:
            return np.zeros((2, 3), np.float32)
        return np.stack([self.points.min(0), self.points.max(0)])

    # -- operations returning new strands ------------------------------------
    def with_points(self, points: np.ndarray) -> Strands:
        """Same topology, colors and widths; new vertex positions (N, 3)."""
        return Strands(points, self.offsets, self.colors, self.widths)

    def with_colors(self, colors) -> Strands:
        """Same geometry and widths; ``colors`` (S, 3) per strand or (N, 3) per vertex."""
        return Strands(self.points, self.offsets, colors, self.widths)

    def subset(self, index) -> Strands:
        """The strands selected by an index array or boolean mask (S,)."""
        idx = np.arange(len(self))[np.asarray(index)]
        counts = self.counts[idx]
        offsets = np.concatenate([[0], np.cumsum(counts)])
        starts = np.repeat(self.offsets[:-1][idx], counts)
        within = np.arange(offsets[-1]) - np.repeat(offsets[:-1], counts)
        rows = starts + within
        return Strands(self.points[rows], offsets, self._vertex_color_rows(rows, idx), self.widths[idx])

    def truncated(self, keep, min_vertices: int = 2) -> Strands:
        """Each strand cut to its first ``keep[i]`` vertices (S,) (at most its own count);
        strands left with fewer than ``min_vertices`` are dropped."""
        keep = np.asarray(keep, dtype=np.int64).reshape(-1)
        if keep.shape != (len(self),):
            raise ValueError(f"truncated: need one count per strand ({len(self)}), got {keep.shape}")
        keep = np.minimum(keep, self.counts)
        stays = keep >= min_vertices
        within = np.arange(self.n_points) - np.repeat(self.offsets[:-1], self.counts)
        kept = (within < np.repeat(keep, self.counts)) & np.repeat(stays, self.counts)
        offsets = np.concatenate([[0], np.cumsum(keep[stays])])
        colors = self._vertex_color_rows(kept, stays)
        return Strands(self.points[kept], offsets, colors, self.widths[stays])

    def rotated(self, view: View, box: Box = FULL) -> Strands:
        """Rotate all strands into ``view`` about the box centre."""
        return self.with_points(view.apply(self.points, box))

    def resampled(self, n: int) -> Strands:
        """Every strand resampled to ``n`` vertices at equal arc-length spacing.

        Strands of zero length keep their root repeated ``n`` times.
        """
        if n < 2:
            raise ValueError(f"resampling needs at least 2 vertices, got {n}")
        s = len(self)
        if s == 0:
            return Strands.empty()
        t = np.linspace(0.0, 1.0, n)
        target = t[None, :] * self.lengths[:, None]  # (S, n) arc length per strand
        arc = self.arclength
        # global sort key: strand index then arc length, so one searchsorted serves all
        big = float(self.lengths.max() + 1.0) * 2.0
        key = self.strand_index * big + arc
        q = (np.arange(s)[:, None] * big + target).ravel()
        hi = np.searchsorted(key, q, side="right")
        first = np.repeat(self.offsets[:-1], n)
        last = np.repeat(self.offsets[1:] - 1, n)
        hi = np.clip(hi, first + 1, np.maximum(last, first + 1))
        hi = np.minimum(hi, last)
        lo = np.maximum(hi - 1, first)
        seg = arc[hi] - arc[lo]
        f = np.where(seg > 0, (target.ravel() - arc[lo]) / np.where(seg > 0, seg, 1.0), 0.0)
        f = np.clip(f, 0.0, 1.0)[:, None]
        p = self.points.astype(np.float64)
        out = p[lo] * (1.0 - f) + p[hi] * f
        colors = self.colors
        if self.per_vertex_colors:
            c = self.colors.astype(np.float64)
            colors = c[lo] * (1.0 - f) + c[hi] * f
        return Strands(out, np.arange(s + 1, dtype=np.int64) * n, colors, self.widths)

    @staticmethod
    def concatenate(items: Sequence[Strands]) -> Strands:
        items = [s for s in items if len(s)]
        if not items:
            return Strands.empty()
        pts = np.concatenate([s.points for s in items])
        counts = np.concatenate([s.counts for s in items])
        per_vertex = any(s.per_vertex_colors for s in items)
        return Strands(
            pts,
            np.concatenate([[0], np.cumsum(counts)]),
            np.concatenate([s.vertex_colors if per_vertex else s.colors for s in items]),
            np.concatenate([s.widths for s in items]),
        )

    def equals(self, other: Strands) -> bool:
        """Bit-exact equality of all arrays."""
        return (
            np.array_equal(self.offsets, other.offsets)
            and np.array_equal(self.points, other.points)
            and np.array_equal(self.colors, other.colors)
            and np.array_equal(self.widths, other.widths)
        )

    def _cached(self, key, make):
        v = self._cache.get(key)
        if v is None:
            v = make()
            if isinstance(v, np.ndarray):
                v.flags.writeable = False
            elif isinstance(v, tuple):
                for a in v:
                    a.flags.writeable = False
            self._cache[key] = v
        return v


def _per_strand(values, n: int, width: int | None, default, name: str) -> np.ndarray:
    shape = (n,) if width is None else (n, width)
    if values is None:
        return np.broadcast_to(np.asarray(default, dtype=np.float32), shape).copy()
    a = np.asarray(values, dtype=np.float32)
    if a.shape != shape:
        try:
            a = np.broadcast_to(a, shape).copy()
        except ValueError:
            raise ValueError(f"{name} must have shape {shape}, got {a.shape}") from None
    else:
        a = a.copy()
    return a


def splice(strands: Strands, idx, wisp: Strands) -> Strands:
    """``strands`` with its strands ``idx`` (K,), increasing, replaced in order by the K strands of
    ``wisp`` (their vertices, colours and widths; per-vertex colours on either side make the result
    per vertex)."""
    idx = np.asarray(idx, dtype=np.int64)
    if len(idx) != len(wisp) or (np.diff(idx) <= 0).any():
        raise ValueError(f"splice: {len(idx)} increasing indices need as many strands, got {len(wisp)}")
    new_counts = strands.counts.copy()
    new_counts[idx] = wisp.counts
    offsets = np.concatenate([[0], np.cumsum(new_counts)])
    changed = np.zeros(len(strands), dtype=bool)
    changed[idx] = True
    keep_new = np.repeat(~changed, new_counts)
    keep_old = np.repeat(~changed, strands.counts)
    out = np.empty((offsets[-1], 3), np.float32)
    out[keep_new] = strands.points[keep_old]
    out[~keep_new] = wisp.points
    if strands.per_vertex_colors or wisp.per_vertex_colors:
        col = np.empty((offsets[-1], 3), np.float32)
        col[keep_new] = strands.vertex_colors[keep_old]
        col[~keep_new] = wisp.vertex_colors
    else:
        col = np.array(strands.colors)
        col[idx] = wisp.colors
    widths = np.array(strands.widths)
    widths[idx] = wisp.widths
    return Strands(out, offsets, col, widths)


def carry_looks(grown: Strands, before: Strands) -> Strands:
    """``grown`` with the colours and widths of ``before`` (another hair on the same scalp): each
    grown strand takes those of the strand whose root is nearest its own; per-vertex colours are
    read at the same fraction of the strand's length (linear between vertices), so a root-to-tip
    gradient or a texture stays as it was along the new strands. What an Update regrows keeps the
    colours the user gave the hair (``pipeline.update_from_maps``)."""
    if len(grown) == 0 or len(before) == 0:
        return grown
    from scipy.spatial import cKDTree

    near = cKDTree(before.roots.astype(np.float64)).query(grown.roots.astype(np.float64))[1]
    widths = before.widths[near]
    if not before.per_vertex_colors:
        return Strands(grown.points, grown.offsets, before.colors[near], widths)
    frac = lambda s: s.arclength / np.maximum(s.lengths, 1e-12)[s.strand_index]  # noqa: E731
    src = near[grown.strand_index]  # the source strand of every grown vertex
    key_before = before.strand_index + np.clip(frac(before), 0.0, 1.0)  # increasing: strand, then fraction
    key = src + np.clip(frac(grown), 0.0, 1.0)
    first, last = before.offsets[src], before.offsets[src + 1] - 1
    hi = np.clip(np.searchsorted(key_before, key, side="left"), first, last)
    lo = np.maximum(hi - 1, first)
    span = key_before[hi] - key_before[lo]
    t = np.where(span > 0, (key - key_before[lo]) / np.where(span > 0, span, 1.0), 0.0)[:, None]
    c = before.colors.astype(np.float64)
    colors = (c[lo] * (1.0 - t) + c[hi] * t).astype(np.float32)
    return Strands(grown.points, grown.offsets, colors, widths)


def resample_spacing(strands: Strands, spacing: float) -> Strands:
    """Every strand resampled at equal arc length, at most ``spacing`` apart (world units).

    Strands of one vertex or zero length are dropped.
    """
    s = strands.subset(np.flatnonzero((strands.counts > 1) & (strands.lengths > 0)))
    if len(s) == 0:
        return Strands.empty()
    lengths = s.lengths
    n = np.maximum(np.ceil(lengths / spacing).astype(np.int64) + 1, 2)
    owner = np.repeat(np.arange(len(s)), n)
    local = np.arange(owner.size) - np.repeat(np.cumsum(n) - n, n)
    target = local / (n[owner] - 1) * lengths[owner]
    big = float(lengths.max()) * 2.0 + 1.0
    key = s.strand_index * big + s.arclength
    hi = np.searchsorted(key, owner * big + target, side="right")
    first, last = s.offsets[:-1][owner], s.offsets[1:][owner] - 1
    hi = np.clip(hi, first + 1, last)
    lo = hi - 1
    seg = s.arclength[hi] - s.arclength[lo]
    f = np.clip((target - s.arclength[lo]) / np.where(seg > 0, seg, 1.0), 0.0, 1.0)[:, None]
    p = s.points.astype(np.float64)
    offsets = np.concatenate([[0], np.cumsum(n)])
    return Strands(p[lo] * (1.0 - f) + p[hi] * f, offsets, s.strand_colors, s.widths)
