"""Conversions between signed distance fields and triangle meshes.

- :func:`surface_nets`: the zero level set of a sampled field on a
  rectilinear grid as a closed, outward-wound triangle mesh.
- :func:`closest_points_on_triangles`: exact point-to-triangle projection.
- :func:`mesh_sdf_grid`: a mesh's signed distance sampled at the cell centres
  of a :class:`~hairsketch.core.frame.Box` (negative inside), its sign by ray
  parity (:func:`~hairsketch.core.zbuffer.mesh_fragments`) and its magnitude
  by exact distance near the surface, propagated outward beyond.

Sign convention everywhere: negative inside, positive outside.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from hairsketch.core.frame import Box
from hairsketch.core.zbuffer import mesh_fragments

__all__ = [
    "sample_field",
    "surface_nets",
    "closest_points_on_triangles",
    "mesh_sdf_grid",
    "vertex_normals",
]

# Around an edge along axis a, the four cells in counter-clockwise order seen
# from the edge's +a end, as offsets (dx, dy, dz) subtracted from the edge's node.
_RING = {
    0: [(0, 1, 1), (0, 0, 1), (0, 0, 0), (0, 1, 0)],  # (y-, z-), (y+, z-), (y+, z+), (y-, z+)
    1: [(1, 0, 1), (1, 0, 0), (0, 0, 0), (0, 0, 1)],  # (z-, x-), (z+, x-), (z+, x+), (z-, x+)
    2: [(1, 1, 0), (0, 1, 0), (0, 0, 0), (1, 0, 0)],  # (x-, y-), (x+, y-), (x+, y+), (x-, y+)
}


def sample_field(
    fn: Callable[[np.ndarray], np.ndarray],
    xs: np.ndarray,
    ys: np.ndarray,
    zs: np.ndarray,
    stride: int = 3,
    lipschitz: float = 1.5,
) -> np.ndarray:
    """Sample a distance-like field on a rectilinear grid, exactly only near its zero set.

    fn : ``fn(points (N, 3)) -> (N,)``, with ``|grad fn| <= lipschitz``
    xs, ys, zs : increasing node coordinates
    returns : (nx, ny, nz) float64; nodes farther than a coarse cell from the
      zero set get the trilinear value of a ``stride`` times coarser sampling,
      which has the right sign there
    """
    axes = [np.asarray(a, dtype=np.float64) for a in (xs, ys, zs)]
    sub = [np.unique(np.r_[np.arange(0, len(a), stride), len(a) - 1]) for a in axes]
    coarse_axes = [a[i] for a, i in zip(axes, sub, strict=True)]
    cg = np.stack(np.meshgrid(*coarse_axes, indexing="ij"), axis=-1).reshape(-1, 3)
    coarse = fn(cg).reshape([len(a) for a in coarse_axes])
    pos = []
    for a, ca in zip(axes, coarse_axes, strict=True):
        j = np.clip(np.searchsorted(ca, a, side="right") - 1, 0, len(ca) - 2)
        pos.append((j, (a - ca[j]) / (ca[j + 1] - ca[j])))
    out = coarse
    for ax, (j, t) in enumerate(pos):
        shape = [1, 1, 1]
        shape[ax] = -1
        lo, hi = np.take(out, j, axis=ax), np.take(out, j + 1, axis=ax)
        out = lo + (hi - lo) * t.reshape(shape)
    # a node is safe when all 8 corners of its coarse cell are farther from the
    # zero set than the cell diagonal (times the Lipschitz bound), on one side
    c = coarse
    cmin = np.minimum.reduce(
        [
            c[i : i + c.shape[0] - 1, k : k + c.shape[1] - 1, m : m + c.shape[2] - 1]
            for i in (0, 1)
            for k in (0, 1)
            for m in (0, 1)
        ]
    )
    cmax = np.maximum.reduce(
        [
            c[i : i + c.shape[0] - 1, k : k + c.shape[1] - 1, m : m + c.shape[2] - 1]
            for i in (0, 1)
            for k in (0, 1)
            for m in (0, 1)
        ]
    )
    reach = lipschitz * np.sqrt(sum(np.max(np.diff(ca)) ** 2 for ca in coarse_axes))
    safe_cell = (cmin > reach) | (cmax < -reach)
    ix = np.ix_(pos[0][0], pos[1][0], pos[2][0])
    exact = ~safe_cell[ix]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    out[exact] = fn(g[exact])
    return out


def surface_nets(
    values: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    zs: np.ndarray,
    snap: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Naive surface nets: one vertex per cell that the surface crosses.

    values : (nx, ny, nz) float field at the nodes ``(xs[i], ys[j], zs[k])``,
      negative inside; it must be positive on the whole grid boundary
    xs, ys, zs : (nx,), (ny,), (nz,) increasing node coordinates (any spacing)
    snap : optional ``snap(points, cell_lo, cell_hi) -> points`` moving each
      vertex (e.g. onto the exact surface) within its cell ``[lo, hi]``
    returns : vertices (V, 3) float64, faces (F, 3) int64 wound counter-clockwise
      seen from outside
    """
    f = np.asarray(values, dtype=np.float64)
    axes = [np.asarray(a, dtype=np.float64) for a in (xs, ys, zs)]
    if f.shape != tuple(len(a) for a in axes):
        raise ValueError(f"values {f.shape} do not match the axes {[len(a) for a in axes]}")
    f = _manifold_signs(f)
    inside = f < 0
    border = np.concatenate([m.ravel() for m in (inside[[0, -1]], inside[:, [0, -1]], inside[..., [0, -1]])])
    if border.any():
        raise ValueError("the field must be outside (>= 0) on the grid boundary")
    cshape = tuple(n - 1 for n in f.shape)
    sums = np.zeros((int(np.prod(cshape)), 3))
    hits = np.zeros(int(np.prod(cshape)))
    quads = []
    for a in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[a], hi[a] = slice(0, -1), slice(1, None)
        cross = inside[tuple(lo)] != inside[tuple(hi)]
        idx = np.argwhere(cross)  # (E, 3) node index of the edge's lower end
        f0, f1 = f[tuple(lo)][cross], f[tuple(hi)][cross]
        t = f0 / (f0 - f1)
        pos = np.stack([axes[b][idx[:, b]] for b in range(3)], axis=1)
        pos[:, a] += t * (axes[a][idx[:, a] + 1] - axes[a][idx[:, a]])
        ring = [idx - np.asarray(o) for o in _RING[a]]
        cells = np.stack([np.ravel_multi_index(r.T, cshape) for r in ring], axis=1)  # (E, 4)
        for k in range(4):
            np.add.at(sums, cells[:, k], pos)
            np.add.at(hits, cells[:, k], 1.0)
        outward_plus = inside[tuple(lo)][cross]  # inside at the low end: normal along +a
        quads.append(np.where(outward_plus[:, None], cells, cells[:, ::-1]))
    quads = np.concatenate(quads)
    used, inverse = np.unique(quads, return_inverse=True)
    quads = inverse.reshape(-1, 4)
    verts = sums[used] / hits[used, None]
    if snap is not None:
        ci = np.stack(np.unravel_index(used, cshape), axis=1)
        lo_c = np.stack([axes[b][ci[:, b]] for b in range(3)], axis=1)
        hi_c = np.stack([axes[b][ci[:, b] + 1] for b in range(3)], axis=1)
        verts = snap(verts, lo_c, hi_c)
    # split each quad along its shorter diagonal
    q = verts[quads]
    d02 = np.sum((q[:, 0] - q[:, 2]) ** 2, axis=1)
    d13 = np.sum((q[:, 1] - q[:, 3]) ** 2, axis=1)
    use02 = (d02 <= d13)[:, None]
    t1 = np.where(use02, quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
    t2 = np.where(use02, quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
    return verts, np.concatenate([t1, t2]).astype(np.int64)


def _cube_table() -> np.ndarray:
    """(256,) bool: cube sign configurations whose inside and outside corners are each connected."""
    corners = [(i, j, k) for k in (0, 1) for j in (0, 1) for i in (0, 1)]  # bit n = i + 2j + 4k
    edges = [
        (m, n)
        for m in range(8)
        for n in range(m + 1, 8)
        if sum(abs(a - b) for a, b in zip(corners[m], corners[n], strict=True)) == 1
    ]
    ok = np.zeros(256, dtype=bool)
    for config in range(256):
        side = [(config >> n) & 1 for n in range(8)]
        good = True
        for s in (0, 1):
            nodes = {n for n in range(8) if side[n] == s}
            if not nodes:
                continue
            seen, todo = set(), [min(nodes)]
            while todo:
                n = todo.pop()
                seen.add(n)
                todo += [b if a == n else a for a, b in edges if n in (a, b) and side[a] == side[b] == s]
                todo = [t for t in todo if t not in seen]
            good &= seen == nodes
        ok[config] = good
    return ok


_CUBE_OK = _cube_table()


def _manifold_signs(f: np.ndarray, max_iter: int = 100) -> np.ndarray:
    """Nudge node values across zero until no face or cube is ambiguous.

    An ambiguous face (diagonal sign pattern) or a cube whose inside (or
    outside) corners are disconnected would make surface nets emit a
    non-manifold edge or vertex; flipping the corner nearest to zero (never
    the same node twice) removes it.
    """
    f = f.copy()
    tiny = 1e-9 * max(float(np.max(np.abs(f))), 1e-300)
    frozen = np.zeros(f.shape, dtype=bool)
    corner = np.array([(i, j, k) for k in (0, 1) for j in (0, 1) for i in (0, 1)])  # bit n = i + 2j + 4k
    n0, n1, n2 = (s - 1 for s in f.shape)
    for _ in range(max_iter):
        inside = f < 0
        views = [inside[i : i + n0, j : j + n1, k : k + n2] for i, j, k in corner]
        config = sum(v.astype(np.int64) << n for n, v in enumerate(views))
        groups = [(np.argwhere(~_CUBE_OK[config]), corner)]
        for a in range(3):
            for side in (0, 1):
                ids = np.flatnonzero(corner[:, a] == side)  # face corners, (b, c) bit order
                s = [views[n] for n in ids]
                amb = (s[0] == s[3]) & (s[1] == s[2]) & (s[0] != s[1])
                groups.append((np.argwhere(amb), corner[ids]))
        picks = []
        for cells, offs in groups:
            if cells.size == 0:
                continue
            cand = (cells[:, None, :] + offs[None]).reshape(-1, 3)
            vals = np.where(frozen[tuple(cand.T)], np.inf, np.abs(f[tuple(cand.T)])).reshape(len(cells), -1)
            if np.any(np.isinf(vals.min(axis=1))):
                raise RuntimeError("could not make the sampled field manifold")
            picks.append(cand.reshape(len(cells), -1, 3)[np.arange(len(cells)), np.argmin(vals, axis=1)])
        if not picks:
            return f
        idx = tuple(np.unique(np.concatenate(picks), axis=0).T)
        f[idx] = np.where(f[idx] < 0, tiny, -tiny)
        frozen[idx] = True
    raise RuntimeError("could not make the sampled field manifold")


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float64 unit vertex normals, angle-weighted face normals."""
    v = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    tri = v[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    out = np.zeros_like(v)
    for k in range(3):
        e1 = tri[:, (k + 1) % 3] - tri[:, k]
        e2 = tri[:, (k + 2) % 3] - tri[:, k]
        cos = np.sum(e1 * e2, axis=1) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300
        )
        ang = np.arccos(np.clip(cos, -1.0, 1.0))
        for c in range(3):
            out[:, c] += np.bincount(faces[:, k], weights=fn[:, c] * ang, minlength=len(v))
    n = np.linalg.norm(out, axis=1, keepdims=True)
    return np.where(n > 0, out / np.maximum(n, 1e-300), [0.0, 1.0, 0.0])


def closest_points_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Closest point of triangle ``(a, b, c)`` to ``p``, row by row (Ericson's regions).

    p, a, b, c : (N, 3) float
    returns : (N, 3) float64
    """
    p, a, b, c = (np.asarray(x, dtype=np.float64) for x in (p, a, b, c))
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = p - b
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = p - c
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    denom = va + vb + vc
    denom = np.where(denom == 0, 1.0, denom)
    v = vb / denom
    w = vc / denom
    out = a + ab * v[:, None] + ac * w[:, None]  # face interior
    with np.errstate(divide="ignore", invalid="ignore"):
        # edges (the vertex regions below take precedence)
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    on_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    out = np.where(on_bc[:, None], b + (c - b) * np.nan_to_num(t_bc)[:, None], out)
    on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    out = np.where(on_ac[:, None], a + ac * np.nan_to_num(t_ac)[:, None], out)
    on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    out = np.where(on_ab[:, None], a + ab * np.nan_to_num(t_ab)[:, None], out)
    out = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, out)
    out = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, out)
    out = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, out)
    return out


def _dot(u, v):
    return np.einsum("ij,ij->i", u, v)


def mesh_sdf_grid(vertices: np.ndarray, faces: np.ndarray, grid: Box, band: float = 2.0) -> np.ndarray:
    """Signed distance of a closed mesh at the cell centres of ``grid``.

    vertices : (V, 3) float world; faces : (F, 3) int, a watertight mesh
    grid : the sampling box; values sit at ``grid.cell_centers()``
    band : cells within ``band`` cells of the surface get exact distances;
      farther ones the distance to the nearest band cell's closest point
    returns : (D, H, W) float32, negative inside (odd ray parity along +z)
    """
    v = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    D, H, W = grid.grid_shape
    g = grid.world_to_grid(v)
    inside = _parity_inside(g, faces, (D, H, W))
    # surface samples, four per face, each tied to its face
    bw = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4]], dtype=np.float64)
    bw /= bw.sum(axis=1, keepdims=True)
    tri = v[faces]
    samples = np.einsum("sk,fkc->fsc", bw, tri).reshape(-1, 3)
    sample_face = np.repeat(np.arange(len(faces)), len(bw))
    # narrow band: cells within `band` cells of any sample
    cell_idx, ok = grid.world_to_cell(samples)
    near = np.zeros((D, H, W), dtype=bool)
    near[tuple(cell_idx[ok].T)] = True
    near = ndimage.binary_dilation(near, iterations=int(np.ceil(band)))
    centers = grid.grid_to_world(np.argwhere(near).astype(np.float64))
    tree = cKDTree(samples)
    k = 3
    _, nbr = tree.query(centers, k=k)
    best = np.full(len(centers), np.inf)
    closest = np.zeros_like(centers)
    for j in range(k):
        fj = sample_face[nbr[:, j]]
        q = closest_points_on_triangles(centers, tri[fj, 0], tri[fj, 1], tri[fj, 2])
        dj = np.linalg.norm(q - centers, axis=1)
        better = dj < best
        best[better], closest[better] = dj[better], q[better]
    dist = np.empty((D, H, W))
    dist[near] = best
    foot = np.zeros((D, H, W, 3))
    foot[near] = closest
    if not near.all():
        # beyond the band: the nearest of the surface points found by the band
        # cells nearest to this cell and to its six neighbours
        _, ind = ndimage.distance_transform_edt(~near, return_indices=True)
        feature = np.pad(np.ravel_multi_index(tuple(ind), (D, H, W)), 1, mode="edge")
        far = ~near
        centers = grid.grid_to_world(np.argwhere(far).astype(np.float64))
        foot = foot.reshape(-1, 3)
        best = np.full(len(centers), np.inf)
        for shift in [(1, 1, 1)] + [
            tuple(1 + s * (a == k) for k in range(3)) for a in range(3) for s in (-1, 1)
        ]:
            window = feature[shift[0] : shift[0] + D, shift[1] : shift[1] + H, shift[2] : shift[2] + W]
            best = np.minimum(best, np.linalg.norm(centers - foot[window[far]], axis=1))
        dist[far] = best
    return np.where(inside, -dist, dist).astype(np.float32)


def _parity_inside(g: np.ndarray, faces: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """(D, H, W) bool: odd number of surface crossings toward +d from each cell centre."""
    D, H, W = shape
    sample, _, d, _ = mesh_fragments(g[:, [2, 1]], g[:, 0], faces, W, H)
    k = np.clip(np.ceil(d), 0, D).astype(np.int64)  # cells strictly below the crossing
    hist = np.zeros((H * W, D + 1), dtype=np.int64)
    np.add.at(hist, (sample, k), 1)
    above = np.cumsum(hist[:, ::-1], axis=1)[:, ::-1]  # above[:, k] = crossings at index >= k
    parity = above[:, 1:] % 2 == 1  # cell d sees crossings with index >= d + 1
    return parity.reshape(H, W, D).transpose(2, 0, 1)
