"""Laplacian deform of a selected wisp: drag a handle in the view plane.

The user presses at ``handle`` (pixels of the view's image, ``project.py``)
and drags to ``target``. In each selected strand the **handle vertices** are
the vertices, roots excepted, whose projection lies within ``radius`` pixels
of the handle. They follow the drag at their own depth: all the handle
vertices of strand ``s`` move by ``w_s * e``, where ``e`` is the drag as a
world vector in the view plane (orthographic, so the same at every depth) and
``w_s = (1 - (d_s / radius)^2)^2`` falls off smoothly across the wisp with the
strand's nearest projected distance ``d_s`` to the handle (1 at the handle, 0
with a zero slope at ``radius``: the strands at the edge of the grab barely
move, so the wisp has no step at its edge). A strand's handle vertices move
rigidly together, so the handle itself neither stretches nor shears.

The other vertices are solved by Laplacian editing (Sorkine et al. 2004): each
strand's differential coordinates ``delta_i = v_i - mean(neighbours of v_i)``
(the uniform Laplacian of the polyline; the tip's single neighbour) are kept
in the least-squares sense, with the roots and the handle vertices as hard
constraints: ``min |L_F x_F + L_C x_C - delta|^2``, i.e. the normal equations
``(L_F^T L_F) x_F = L_F^T (delta - L_C x_C)``. Their matrix depends only on the
selection, the handle and the radius: it is factorized once (``splu`` on the
block-pentadiagonal sparse matrix, natural order: no fill). The constraints
move along one vector, ``x_C = x_C0 + w ⊗ e``, so the solution is
``x_F = x_F0 + phi_F ⊗ e`` with ``phi_F = -(L_F^T L_F)^-1 L_F^T L_C w``: one
back-substitution at construction gives the response to every drag, and
:meth:`WispDeform.solve` is that response scaled by the drag, then the passes
below. The energy is second order, so the displacement is smooth (C1) where a
handle run meets the free vertices: no kink along a strand.

Laplacian coordinates do not preserve lengths. Afterwards a few
position-based passes restore each segment's length (the segments in two
colours, even then odd, each pass solving every distance constraint of a
colour exactly; roots and handle vertices do not move), and vertices that
went inside the bust are pushed out along its distance gradient
(``checks.push_out_of_bust``; a handle target inside the bust moves to its
surface, the one case where a handle misses its target). The length change
left is what the drag forces between a fixed root and a moved handle; it is
measured in tests/test_tools_deform.py and docs/BENCHMARKS.md.
Unselected strands, and selected ones with no vertex within ``radius``, are
returned bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as splinalg

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, Box, View
from hairsketch.core.strands import Strands
from hairsketch.tools.checks import check_hair, check_number, check_selection, push_out_of_bust
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import check_image_size, project_points, unproject

__all__ = ["WispDeform", "deform_wisp", "falloff", "LENGTH_PASSES"]

#: Length-restoring local-global passes after the Laplacian solve (one back-substitution each).
LENGTH_PASSES = 10
#: Passes that spread a vertex's push out of the bust to its strand neighbours.
CONTACT_SPREAD = 12


def falloff(r: np.ndarray) -> np.ndarray:
    """(1 - r^2)^2 for r < 1, else 0: 1 at the handle, zero value and slope at the radius."""
    r = np.asarray(r, dtype=np.float64)
    return np.where(r < 1.0, (1.0 - np.minimum(r, 1.0) ** 2) ** 2, 0.0)


def _point(xy, tool: str, what: str) -> np.ndarray:
    try:
        p = np.asarray(xy, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ToolError(f"{tool}: the {what} must be a pixel point [x, y]") from None
    if p.shape != (2,) or not np.isfinite(p).all():
        raise ToolError(
            f"{tool}: the {what} must be a finite pixel point [x, y], got {np.asarray(xy).tolist()}"
        )
    return p


def uniform_laplacian(offsets: np.ndarray) -> sparse.csr_matrix:
    """(n, n) uniform polyline Laplacian: row i is ``v_i - mean(neighbours)`` within each strand.

    offsets : (S + 1,) of strands with at least 2 vertices each
    """
    n = int(offsets[-1])
    i = np.arange(n)
    first = np.zeros(n, dtype=bool)
    first[offsets[:-1]] = True
    last = np.zeros(n, dtype=bool)
    last[offsets[1:] - 1] = True
    has_prev, has_next = ~first, ~last
    deg = has_prev.astype(np.float64) + has_next
    rows = np.concatenate([i, i[has_prev], i[has_next]])
    cols = np.concatenate([i, i[has_prev] - 1, i[has_next] + 1])
    vals = np.concatenate([np.ones(n), -1.0 / deg[has_prev], -1.0 / deg[has_next]])
    return sparse.csr_matrix((vals, (rows, cols)), shape=(n, n))


class WispDeform:
    """One drag of a selected wisp: factorized on press, solved per drag update.

    strands : the hair; selection : (S,) bool, the wisp (must not be empty)
    view, image_size : the image the handle is in (``project.py``)
    handle : (2,) px where the drag starts; radius : px, the grab radius
    bust : the bust to stay outside of (None: ``Bust.default()``)
    """

    def __init__(
        self,
        strands: Strands,
        selection,
        view: View,
        image_size,
        handle,
        radius: float,
        *,
        bust: Bust | None = None,
        box: Box = FULL,
    ):
        tool = "deform"
        strands = check_hair(strands, tool)
        sel = check_selection(selection, len(strands), tool, allow_none=False)
        self.image_size = check_image_size(image_size, tool)
        self.handle = _point(handle, tool, "handle")
        self.radius = check_number(radius, tool, "radius")
        self.strands, self.view, self.box, self.bust = strands, view, box, bust

        cand = np.flatnonzero(sel & (strands.counts >= 2))
        sub = strands.subset(cand)
        xy, _ = project_points(sub.points, view, self.image_size, box)
        dist = np.linalg.norm(xy - self.handle, axis=1)
        is_root = np.zeros(sub.n_points, dtype=bool)
        is_root[sub.offsets[:-1]] = True
        near = (dist <= self.radius) & ~is_root
        d_min = np.full(len(sub), np.inf)
        np.minimum.at(d_min, sub.strand_index[near], dist[near])
        w_strand = falloff(d_min / self.radius)
        moving = w_strand > 0
        if not moving.any():
            raise ToolError(f"deform: no selected strand passes within {self.radius:g} px of the handle")
        self.moved = cand[moving]  # strands that move, indices into the input
        part = sub.subset(np.flatnonzero(moving))
        keep_rows = np.repeat(moving, sub.counts)
        near = near[keep_rows]
        w = np.where(near, np.repeat(w_strand[moving], part.counts), 0.0)

        # rows of the moved strands' vertices in the full packed array
        starts = np.repeat(strands.offsets[:-1][self.moved], part.counts)
        self._rows = starts + np.arange(part.n_points) - np.repeat(part.offsets[:-1], part.counts)
        self._p0 = part.points.astype(np.float64)
        fixed = near.copy()
        fixed[part.offsets[:-1]] = True  # roots
        self._fixed = fixed
        self._strand, self._offsets = part.strand_index, part.offsets
        self._not_root = np.ones(part.n_points, dtype=bool)
        self._not_root[part.offsets[:-1]] = False
        self._clear = np.maximum((bust if bust is not None else Bust.default()).sdf(self._p0), 0.0)

        lap = uniform_laplacian(part.offsets).tocsc()
        free = np.flatnonzero(~fixed)
        lf, lc = lap[:, free], lap[:, np.flatnonzero(fixed)]
        self._lu = splinalg.splu((lf.T @ lf).tocsc(), permc_spec="NATURAL")
        phi = w.copy()
        if free.size:
            phi[free] = -self._lu.solve(lf.T @ (lc @ w[fixed]))
        self._phi = phi  # (n,) the displacement per unit drag, along e
        self._segments(part)

    def _segments(self, part: Strands) -> None:
        """The closed runs (free vertices between two fixed ones) for the length passes.

        After the Laplacian solve a run that ends at a strand's tip hangs from
        one fixed vertex and moves rigidly with it (its differential coordinates
        are met exactly), so only the closed runs, from a root or handle vertex
        to the next handle vertex, need their lengths restored. They are packed
        end to end: run ``r`` is ``p[J[o[r]:o[r + 1]]]``, its two ends fixed.
        """
        n = part.n_points
        anchor = np.flatnonzero(self._fixed)  # roots are fixed: every free vertex follows one
        nxt = np.append(anchor[1:], n)
        strand = part.strand_index
        closed = (nxt < n) & (nxt - anchor > 1)
        closed[closed] &= strand[anchor[closed]] == strand[np.minimum(nxt[closed], n - 1)]
        lo, hi = anchor[closed], nxt[closed]  # run r: vertices lo[r] .. hi[r]
        size = hi - lo + 1
        o = np.append(0, np.cumsum(size))
        self._J = np.repeat(lo, size) + np.arange(o[-1]) - np.repeat(o[:-1], size)
        self._o, self._size = o, size
        interior = np.ones(o[-1], dtype=bool)
        interior[o[:-1]] = False
        interior[o[1:] - 1] = False
        self._interior = interior  # the vertices the passes write
        self._run_of = np.repeat(np.arange(size.size), size)
        real = np.ones(max(o[-1] - 1, 0))
        real[o[1:-1] - 1] = 0.0  # the edge from one run's end to the next run's start
        q0 = self._p0[self._J]
        self._rest = np.linalg.norm(np.diff(q0, axis=0), axis=1) * real
        self._local = (np.arange(o[-1]) - np.repeat(o[:-1], size)).astype(np.float64)

    def _restore_lengths(self, p: np.ndarray, passes: int | None = None) -> np.ndarray:
        """Local-global passes toward the rest lengths; fixed vertices stay where they are.

        Local: each edge's target is its current direction at its rest length.
        Global: ``min sum |x_j - x_i - target|^2`` with the fixed vertices as
        constraints; on a polyline the runs decouple, and a closed run is solved
        exactly by summing its targets from its first vertex and spreading the
        error at its last vertex evenly over its edges.
        """
        o, size = self._o, self._size
        if o[-1] == 0:
            return p
        q = np.ascontiguousarray(p[self._J].T)  # (3, M): one contiguous row per component
        first, last = o[:-1], o[1:] - 1
        c = np.zeros_like(q)
        run = self._run_of
        for _ in range(LENGTH_PASSES if passes is None else passes):
            t = np.diff(q, axis=1)
            t *= self._rest / np.sqrt(np.maximum(t[0] * t[0] + t[1] * t[1] + t[2] * t[2], 1e-24))
            np.cumsum(t, axis=1, out=c[:, 1:])  # c[:, k]: the targets summed up to vertex k
            start = q[:, first] - c[:, first]
            gap = (q[:, last] - q[:, first] - (c[:, last] - c[:, first])) / (size - 1)
            x = c + start[:, run] + gap[:, run] * self._local
            np.copyto(q, x, where=self._interior)
        p[self._J] = q.T
        return p

    def _out_of_bust(self, p: np.ndarray) -> np.ndarray:
        """Vertices pushed out of the bust, the push spread smoothly along their strands.

        A vertex pushed out alone would kink its strand; the push of each vertex is
        dilated to its neighbours (``CONTACT_SPREAD`` passes, each keeping the
        larger of a vertex's own push and the mean of its neighbours'), so the
        strand bends over the surface; roots and handle vertices keep their own.
        A last exact push catches what the spread left inside.
        """
        # only a vertex that moved farther than its distance to the bust can be inside now
        risky = self._not_root & (np.einsum("ij,ij->i", p - self._p0, p - self._p0) >= self._clear**2)
        pushed = push_out_of_bust(p, self.bust, risky)
        d = pushed - p
        hit = np.flatnonzero(np.any(d != 0.0, axis=1))
        if hit.size == 0:
            return pushed
        n = len(p)
        near = np.zeros(n, dtype=bool)
        for k in range(-CONTACT_SPREAD, CONTACT_SPREAD + 1):  # the vertices a spread can reach
            j = np.clip(hit + k, 0, n - 1)
            near[j[self._strand[j] == self._strand[hit]]] = True
        rows = np.flatnonzero(near)
        idx = np.arange(rows.size)
        prev, nxt = np.maximum(idx - 1, 0), np.minimum(idx + 1, rows.size - 1)
        same = self._strand[rows]
        prev = np.where((rows[prev] == rows - 1) & (self._strand[rows[prev]] == same), prev, idx)
        nxt = np.where((rows[nxt] == rows + 1) & (self._strand[rows[nxt]] == same), nxt, idx)
        u = d[rows]
        free = ~self._fixed[rows]
        for _ in range(CONTACT_SPREAD):
            blur = 0.5 * (u[prev] + u[nxt])
            grow = free & (np.einsum("ij,ij->i", blur, blur) > np.einsum("ij,ij->i", u, u))
            u[grow] = blur[grow]
        p[rows] += u
        return push_out_of_bust(p, self.bust, near & self._not_root)

    def drag_vector(self, target) -> np.ndarray:
        """(3,) world displacement of a drag from the handle to ``target`` (px), in the view plane."""
        target = _point(target, "deform", "target")
        ends = unproject(np.stack([self.handle, target]), np.zeros(2), self.view, self.image_size, self.box)
        return ends[1] - ends[0]

    def solve(self, target, *, passes: int | None = None) -> Strands:
        """The hair with the wisp dragged from the handle to ``target`` (2,) px.

        ``passes``: length passes (None: :data:`LENGTH_PASSES`); a live preview may
        use fewer (the lengths are then less exact) and solve again on release.
        """
        e = self.drag_vector(target)
        p = self._restore_lengths(self._p0 + self._phi[:, None] * e[None, :], passes)
        p = self._out_of_bust(p)
        points = np.array(self.strands.points)
        points[self._rows] = p.astype(np.float32)
        return Strands(points, self.strands.offsets, self.strands.colors, self.strands.widths)


def deform_wisp(
    strands: Strands,
    selection,
    view: View,
    image_size,
    handle,
    target,
    radius: float,
    *,
    bust: Bust | None = None,
    box: Box = FULL,
) -> Strands:
    """One drag from ``handle`` to ``target`` (px) of the selected wisp; see :class:`WispDeform`."""
    return WispDeform(strands, selection, view, image_size, handle, radius, bust=bust, box=box).solve(target)
