"""The bust: a closed mesh in the canonical frame, its distance field and its scalp.

Conventions (docs/CONVENTIONS.md):

- ``Bust.sdf`` is a signed distance, **negative inside** the bust, positive
  outside, in world units. It is sampled on a grid of FULL-sized cells aligned
  with the FULL lattice (its nodes are FULL cell centres), covering the
  mesh's bounds plus three cells (clipped to the FULL box plus three cells),
  and interpolated trilinearly; outside that grid it adds the distance to the
  grid. Node values are exact mesh distances within two cells of the surface
  and upper bounds (a few mm at most) beyond; the sign is exact (ray parity).
- The scalp is a purely geometric rule of the canonical frame, so that it
  applies to any bust in that frame; see :func:`scalp_mask` and
  :data:`HAIRLINE`.
- Depth maps follow the paper: ``box.normalize_depth(z)`` of the nearest bust
  surface toward the camera (+z), clipped to [0, 1], 0 where no hit.
"""

from __future__ import annotations

import functools
import io
from collections import OrderedDict
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from hairsketch.core.bust_cache import load_table, mesh_hash, save_table
from hairsketch.core.frame import FULL, Box, View
from hairsketch.core.mesher import mesh_sdf_grid, vertex_normals
from hairsketch.core.zbuffer import Raster, rasterize_mesh

__all__ = [
    "Bust",
    "BustError",
    "HAIRLINE",
    "HAIRLINE_AXIS_Z",
    "HEAD_RADIUS",
    "MAX_HAIRLINE_DROP",
    "MIN_SCALP_AREA",
    "forehead_weight",
    "hairline_azimuth",
    "scalp_mask",
]


class BustError(ValueError):
    """A bust file or bust arrays that cannot be used."""


#: The hairline as ``(azimuth in degrees, lowest scalp y)`` knots, linear in
#: between. The azimuth of a point is ``atan2(|x|, z - HAIRLINE_AXIS_Z)`` in
#: degrees: 0 straight ahead (the face), 90 at the ears, 180 at the back.
#: Forehead (0-45, y >= 1.835 at the centre), temples (45-62), sideburns in
#: front of the ears (65-78, down to y = 1.70), an arc over the ears
#: (80-104, y >= 1.766-1.772), behind the ears (104-118), and the nape
#: (140-180, down to y = 1.627).
HAIRLINE = (
    (0.0, 1.835),
    (30.0, 1.828),
    (45.0, 1.812),
    (56.0, 1.795),
    (62.0, 1.770),
    (65.0, 1.700),
    (78.0, 1.700),
    (80.0, 1.766),
    (92.0, 1.772),
    (104.0, 1.766),
    (110.0, 1.725),
    (118.0, 1.690),
    (140.0, 1.645),
    (160.0, 1.630),
    (180.0, 1.627),
)
#: z of the vertical axis that hairline azimuths are measured around.
HAIRLINE_AXIS_Z = -0.01


#: The head region: within this distance of the hairline axis, and y <= 2.1.
HEAD_RADIUS = 0.2
#: A bust whose scalp is smaller than this (units squared) is not in the frame;
#: the default bust's scalp is about 0.09.
MIN_SCALP_AREA = 0.01


#: The most a style may lower the forehead hairline (world units, about 3.3 cm).
MAX_HAIRLINE_DROP = 0.04


def hairline_azimuth(points: np.ndarray) -> np.ndarray:
    """(...,) degrees in [0, 180]: the azimuth the hairline rule reads (0 the face, 180 the back)."""
    p = np.asarray(points, dtype=np.float64)
    return np.degrees(np.arctan2(np.abs(p[..., 0]), p[..., 2] - HAIRLINE_AXIS_Z))


def forehead_weight(azimuth) -> np.ndarray:
    """1 over the forehead (azimuth <= 45 degrees), 0 from the temples (62) back, linear between."""
    return np.clip((62.0 - np.asarray(azimuth, np.float64)) / 17.0, 0.0, 1.0)


def scalp_mask(points: np.ndarray, drop=0.0) -> np.ndarray:
    """The hairline rule: a point is scalp when ``y >= hairline(azimuth) - drop``.

    The point must also lie in the head region: within :data:`HEAD_RADIUS`
    of the vertical axis ``x = 0, z = HAIRLINE_AXIS_Z`` and at ``y <= 2.1``.

    points : (..., 3) float world (canonical frame, not a rotated view)
    drop : how far the hairline is lowered (a low fringe, a widow's peak): a float
        lowers the forehead (azimuth up to 45 degrees, fading to 0 at the temples,
        62), a callable ``azimuth degrees (...,) -> (...,)`` gives the drop itself;
        0 is the rule above
    returns : (...,) bool; the rule ignores the surface, test surface points
    """
    p = np.asarray(points, dtype=np.float64)
    x, y, z = p[..., 0], p[..., 1], p[..., 2] - HAIRLINE_AXIS_Z
    az = hairline_azimuth(p)
    knots = np.asarray(HAIRLINE)
    near = (x * x + z * z <= HEAD_RADIUS**2) & (y <= 2.1)
    low = drop(az) if callable(drop) else drop * forehead_weight(az)
    return near & (y >= np.interp(az, knots[:, 0], knots[:, 1]) - low)


class Bust:
    """A watertight, outward-wound triangle mesh in the canonical frame.

    vertices : (V, 3) float64 world; faces : (F, 3) int64 (read-only)
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, name: str = "bust"):
        v = np.array(vertices, dtype=np.float64).reshape(-1, 3)
        f = np.array(faces, dtype=np.int64).reshape(-1, 3)
        if len(f) == 0 or not np.all(np.isfinite(v)):
            raise BustError(f"{name}: a bust needs faces and finite vertices")
        if f.min() < 0 or f.max() >= len(v):
            raise BustError(f"{name}: faces index vertices that do not exist")
        _check_closed(f, name)
        if _signed_volume(v, f) <= 0:
            raise BustError(f"{name}: faces are wound inward (negative volume)")
        v.flags.writeable = False
        f.flags.writeable = False
        self.vertices, self.faces, self.name = v, f, name
        self._cache: dict = {}
        self._images: OrderedDict = OrderedDict()

    # -- construction ---------------------------------------------------------
    @classmethod
    def default(cls) -> Bust:
        """The procedural bust (see :mod:`hairsketch.core.bust_shape`), cached per process."""
        return _default_bust()

    @classmethod
    def from_obj(cls, path: str | Path) -> Bust:
        """A user's bust mesh (OBJ, canonical frame). Non-watertight meshes raise :class:`BustError`.

        Inconsistent or inverted winding is repaired; everything else is the
        user's to fix.
        """
        import trimesh

        path = Path(path)
        if not path.is_file():
            raise BustError(f"{path}: no such bust file")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise BustError(f"{path}: not a text OBJ file") from None
        try:
            mesh = trimesh.load(io.StringIO(text), file_type="obj", force="mesh", process=True)
        except Exception as exc:  # trimesh raises many kinds for broken files
            raise BustError(f"{path}: cannot read the OBJ file ({exc})") from None
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise BustError(f"{path}: the OBJ file holds no triangle mesh")
        mesh.remove_unreferenced_vertices()
        if not mesh.is_watertight:
            raise BustError(f"{path}: the bust mesh is not watertight (it has holes or non-manifold edges)")
        if not mesh.is_winding_consistent:
            trimesh.repair.fix_winding(mesh)
        if mesh.volume < 0:
            mesh.invert()
        bust = cls(mesh.vertices, mesh.faces, name=str(path))
        if bust.scalp_area() < MIN_SCALP_AREA:
            raise BustError(
                f"{path}: no scalp found; is the bust in the canonical frame "
                "(y up, face toward +z, head top near y = 1.887)?"
            )
        return bust

    # -- derived arrays ---------------------------------------------------------
    def _cached(self, key, make):
        if key not in self._cache:
            value = make()
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            self._cache[key] = value
        return self._cache[key]

    @property
    def mesh_key(self) -> str:
        """The sha256 of the mesh (vertices and faces): the key of its tables on disk."""
        return self._cached("mesh_key", lambda: mesh_hash(self.vertices, self.faces))

    def stored(self, name: str, make, check=None):
        """``make()`` kept in memory and in the disk cache (:mod:`hairsketch.core.bust_cache`).

        make : () -> an array or a tuple of arrays (read-only once stored)
        check : value -> bool, whether a table read from disk has the expected shape;
            one that fails is recomputed and rewritten
        """

        def load_or_make():
            value = load_table(self.mesh_key, name)
            if value is None or (check is not None and not check(value)):
                value = make()
                save_table(self.mesh_key, name, value)
            for a in value if isinstance(value, tuple) else (value,):
                a.flags.writeable = False
            return value

        return self._cached(("stored", name), load_or_make)

    @property
    def vertex_normals(self) -> np.ndarray:
        """(V, 3) float64 unit outward normals (angle-weighted)."""
        return self._cached("vn", lambda: vertex_normals(self.vertices, self.faces))

    @property
    def sdf_box(self) -> Box:
        """The grid the distance field is sampled on (FULL cells, aligned with FULL)."""
        return self._cached("sdf_box", lambda: _sdf_box(self.vertices))

    @property
    def sdf_grid(self) -> np.ndarray:
        """(D, H, W) float32 signed distance at ``sdf_box`` cell centres."""
        box = self.sdf_box
        return self.stored(
            "sdf",
            lambda: mesh_sdf_grid(self.vertices, self.faces, box).astype(np.float32, copy=False),
            lambda g: g.shape == tuple(box.grid_shape) and g.dtype == np.float32,
        )

    # -- distance ---------------------------------------------------------------
    def sdf(self, points: np.ndarray) -> np.ndarray:
        """Signed distance, negative inside.

        points : (..., 3) float world
        returns : (...,) float64
        """
        p = np.asarray(points, dtype=np.float64)
        shape = p.shape[:-1]
        p = p.reshape(-1, 3)
        box, grid = self.sdf_box, self.sdf_grid
        g = box.world_to_grid(p)
        d = ndimage.map_coordinates(grid, g.T, order=1, mode="nearest", prefilter=False)
        d = d.astype(np.float64)
        top = np.asarray(grid.shape, dtype=np.float64) - 1.0
        if g.size and (g.min() < 0 or (g - top).max() > 0):  # flat reductions: fast
            rows = np.flatnonzero(np.any((g < 0) | (g > top), axis=1))
            lo, hi = self._cached("sdf_span", lambda: _centre_span(box))
            q = p[rows]
            d[rows] += np.linalg.norm(q - np.clip(q, lo, hi), axis=1)
        return d.reshape(shape)

    def sdf_cells(self, box: Box = FULL, view: View | None = None) -> np.ndarray:
        """:meth:`sdf` at every cell centre of ``box`` taken in ``view``'s frame (the bust as
        that view sees it; None: the world frame), (D, H, W) float32.

        The same values as ``sdf(view.unapply(box.cell_centers()))``, in one affine resampling
        of the distance grid instead of 1.6 M points looked up one by one (about a third of the time).
        """
        own = self.sdf_box
        shape = tuple(box.grid_shape)
        # grid (d, h, w) of ``box`` -> its world (x, y, z) -> the world frame -> ``own``'s grid
        to_world = np.zeros((3, 3))
        to_world[0, 2], to_world[1, 1], to_world[2, 0] = box.cell, -box.cell, box.cell
        at = box.grid_to_world(np.zeros(3))
        rot = np.eye(3) if view is None else view.matrix.T  # unapply: R^T (p - c) + c
        c = box.center
        m_world = rot @ to_world
        o_world = rot @ (at - c) + c
        to_grid = np.zeros((3, 3))
        to_grid[0, 2], to_grid[1, 1], to_grid[2, 0] = 1 / own.cell, -1 / own.cell, 1 / own.cell
        g0 = own.world_to_grid(np.zeros(3))
        m = to_grid @ m_world
        o = to_grid @ o_world + g0
        grid = self.sdf_grid
        out = ndimage.affine_transform(
            grid, m, o, output_shape=shape, order=1, mode="nearest", prefilter=False, output=np.float32
        )
        lo, hi = self._cached("sdf_span", lambda: _centre_span(own))
        excess = np.zeros(shape, np.float32)
        axes = [np.arange(n, dtype=np.float64) for n in shape]
        for k in range(3):  # beyond ``own``'s cell centres sdf adds the distance to them (world)
            q = (m_world[k, 0] * axes[0])[:, None, None] + (m_world[k, 1] * axes[1])[:, None]
            q = q + (m_world[k, 2] * axes[2] + o_world[k])
            e = q - np.clip(q, lo[k], hi[k])
            excess += e * e
        out += np.sqrt(excess)
        return out

    def sdf_gradient(self, points: np.ndarray) -> np.ndarray:
        """Unit outward direction of the distance field (central differences).

        points : (..., 3) float world
        returns : (..., 3) float64 unit vectors ((0, 1, 0) where the field is flat)
        """
        p = np.asarray(points, dtype=np.float64)
        shape = p.shape
        p = p.reshape(-1, 3)
        h = 0.5 * self.sdf_box.cell
        g = np.empty_like(p)
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            g[:, k] = self.sdf(p + e) - self.sdf(p - e)
        n = np.linalg.norm(g, axis=1, keepdims=True)
        g = np.where(n > 1e-12, g / np.maximum(n, 1e-12), [0.0, 1.0, 0.0])
        return g.reshape(shape)

    def project_out(self, points: np.ndarray, offset: float = 0.0, iterations: int = 4) -> np.ndarray:
        """Push points that are inside, or within ``offset`` of the surface, out to ``sdf = offset``.

        points : (N, 3) float world; returns : (N, 3) of the same dtype. Points
        already farther than ``offset`` are returned unchanged.
        """
        p0 = np.asarray(points)
        p = p0.astype(np.float64).reshape(-1, 3).copy()
        for _ in range(iterations):
            d = self.sdf(p)
            need = np.flatnonzero(d < offset - 1e-7)
            if need.size == 0:
                break
            p[need] += (offset - d[need])[:, None] * self.sdf_gradient(p[need])
        dtype = p0.dtype if np.issubdtype(p0.dtype, np.floating) else np.float64
        return p.astype(dtype).reshape(p0.shape)

    # -- scalp ------------------------------------------------------------------
    def is_scalp(self, points: np.ndarray, tol: float | None = None) -> np.ndarray:
        """(...,) bool: the hairline rule, and ``|sdf| <= tol`` when ``tol`` is given."""
        mask = scalp_mask(points)
        if tol is not None:
            mask &= np.abs(self.sdf(points)) <= tol
        return mask

    def _scalp_faces(self, drop: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        def make():
            tri = self.vertices[self.faces]
            any_in = scalp_mask(tri, drop).any(axis=1)
            ids = np.flatnonzero(any_in)
            area = 0.5 * np.linalg.norm(
                np.cross(tri[ids, 1] - tri[ids, 0], tri[ids, 2] - tri[ids, 0]), axis=1
            )
            return ids, area

        return self._cached("scalp_faces" if drop == 0.0 else ("scalp_faces", float(drop)), make)

    def scalp_area(self) -> float:
        """Approximate scalp area (world units squared), from face centroids."""
        ids, area = self._scalp_faces()
        if ids.size == 0:
            return 0.0
        centroids = self.vertices[self.faces[ids]].mean(axis=1)
        return float(area[scalp_mask(centroids)].sum())

    def scalp_roots(self, n: int = 10000, seed: int = 0, drop: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Blue-noise hair roots on the scalp, deterministic per seed.

        drop : lower the hairline by this much (see :func:`scalp_mask`); 0 is the scalp rule

        returns : roots (n, 3) float32 on the mesh surface, normals (n, 3)
          float32 unit outward (interpolated vertex normals)
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise BustError(f"the number of roots must be a positive integer, got {n!r}")
        drop = float(drop)
        ids, area = self._scalp_faces(drop)
        if ids.size == 0:
            raise BustError(f"{self.name}: the bust has no scalp")

        def make():
            rng = np.random.default_rng(int(seed))
            tri = self.vertices[self.faces[ids]]
            keep = scalp_mask if drop == 0.0 else (lambda q: scalp_mask(q, drop))
            p, face, bary = _poisson_disk(tri, area, keep, int(n), rng)
            nrm = np.einsum("nk,nkc->nc", bary, self.vertex_normals[self.faces[ids[face]]])
            nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
            out = p.astype(np.float32), nrm.astype(np.float32)
            for a in out:
                a.flags.writeable = False
            return out

        # roots are reused across hairstyles (read-only); keep the cache bounded
        roots = [
            k
            for k in self._cache
            if isinstance(k, tuple) and (k[0] == "roots" or str(k[1]).startswith("roots-"))
        ]
        if len(roots) >= 32:
            del self._cache[roots[0]]

        def check(v):
            return len(v) == 2 and all(a.shape == (int(n), 3) and a.dtype == np.float32 for a in v)

        if drop != 0.0:  # a lowered hairline (the v2 styles): kept in memory only
            return self._cached(("roots", int(n), int(seed), drop), make)
        return self.stored(f"roots-{int(n)}-{int(seed)}", make, check)

    # -- images -----------------------------------------------------------------
    def raster(self, view: View = View(), size: int = 128, box: Box = FULL) -> Raster:
        """The bust z-buffered in ``view`` (see :func:`~hairsketch.core.zbuffer.rasterize_mesh`)."""
        return rasterize_mesh(view.apply(self.vertices, box), self.faces, size, box, cull_backfaces=True)

    def front_z(self, view: View = View(), size: int = 128, box: Box = FULL) -> np.ndarray:
        """(size, size) float64 world z of the nearest bust surface in the view, -inf where none.

        The last 16 results are kept (read-only).
        """
        key = (view, size, box)
        images = self._images
        if key in images:
            images.move_to_end(key)
            return images[key]
        z = self.raster(view, size, box).z
        z.flags.writeable = False
        images[key] = z
        if len(images) > 16:
            images.popitem(last=False)
        return z

    def depth_map(self, view: View = View(), size: int = 128, box: Box = FULL) -> np.ndarray:
        """(size, size) float32 normalized depth ``box.normalize_depth(z)`` in [0, 1], 0 where no hit."""
        z = self.front_z(view, size, box)
        hit = np.isfinite(z)
        d = np.zeros(z.shape, dtype=np.float32)
        d[hit] = np.clip(box.normalize_depth(z[hit]), 0.0, 1.0)
        return d


# -- blue noise -------------------------------------------------------------------
def _poisson_disk(tri, area, keep, n, rng, oversample=5):
    """``n`` well-spread points on triangles ``tri`` (T, 3, 3) where ``keep(points)`` holds.

    Area-weighted candidates (about ``oversample * n`` kept); a greedy maximal
    independent set in random priority order (dart throwing) at the largest
    radius, bisected in units of ``r_hex`` (the spacing of a hexagonal packing
    of ``n`` points), that still keeps ``n`` points; weighted elimination of
    the few surplus points.
    returns : points (n, 3) float64, triangle index (n,), barycentrics (n, 3)
    """
    cdf = np.cumsum(area)
    total = cdf[-1]
    pts, fid, bw = [], [], []
    count, draws = 0, 0
    while count < oversample * n:
        m = max(int(1.3 * (oversample * n - count) * total / max(_kept_area(tri, area, keep), 1e-12)), 1024)
        f = np.minimum(np.searchsorted(cdf, rng.random(m) * total, side="right"), len(area) - 1)
        r1, r2 = np.sqrt(rng.random(m)), rng.random(m)
        b = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
        p = np.einsum("nk,nkc->nc", b, tri[f])
        ok = keep(p)
        pts.append(p[ok])
        fid.append(f[ok])
        bw.append(b[ok])
        count += int(ok.sum())
        draws += 1
        if draws > 20:
            raise BustError("the scalp is too small to place the requested roots")
    p, f, b = np.concatenate(pts), np.concatenate(fid), np.concatenate(bw)
    scalp = _kept_area(tri, area, keep)
    r_hex = np.sqrt(2.0 * scalp / (np.sqrt(3.0) * n))
    pairs = cKDTree(p).query_pairs(0.8 * r_hex, output_type="ndarray")
    dist = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
    priority = rng.permutation(len(p))
    lo, hi = 0.5, 0.8  # bisect the largest radius (in r_hex) whose set still holds n points
    chosen = _greedy_independent_set(len(p), pairs[dist < hi * r_hex], priority)
    if chosen.size < n:
        chosen = _greedy_independent_set(len(p), pairs[dist < lo * r_hex], priority)
        lo = lo if chosen.size >= n else 0.0
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            trial = _greedy_independent_set(len(p), pairs[dist < mid * r_hex], priority)
            if trial.size >= n:
                lo, chosen = mid, trial
            else:
                hi = mid
        if chosen.size < n:
            chosen = np.arange(len(p))
    chosen = _eliminate(p, chosen, n, r_hex)
    return p[chosen], f[chosen], b[chosen]


def _kept_area(tri, area, keep):
    return float(area[keep(tri.mean(axis=1))].sum())


def _greedy_independent_set(m, pairs, priority):
    """Indices accepted by visiting nodes in decreasing priority, skipping neighbours of accepted ones."""
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    state = np.zeros(m, dtype=np.int8)  # 0 undecided, 1 accepted, 2 rejected
    while True:
        live = (state[src] == 0) & (state[dst] == 0)
        src, dst = src[live], dst[live]
        best = np.full(m, -1, dtype=np.int64)
        np.maximum.at(best, src, priority[dst])
        win = (state == 0) & (priority > best)
        state[win] = 1
        state[dst[win[src]]] = 2
        if not np.any(state == 0):
            return np.flatnonzero(state == 1)


def _eliminate(p, chosen, n, reach):
    """Drop the most crowded points until ``n`` remain (batched weighted sample elimination).

    Weights are Yuksel's ``sum (1 - d / reach) ** 8`` over neighbours within
    ``reach``; each round removes the points heavier than all their live
    neighbours, heaviest first.
    """
    chosen = np.sort(chosen)
    q = p[chosen]
    pairs = cKDTree(q).query_pairs(reach, output_type="ndarray")
    w = (1.0 - np.linalg.norm(q[pairs[:, 0]] - q[pairs[:, 1]], axis=1) / reach) ** 8
    alive = np.ones(len(q), dtype=bool)
    while alive.sum() > n:
        live = alive[pairs[:, 0]] & alive[pairs[:, 1]]
        pairs, w = pairs[live], w[live]
        weight = np.bincount(pairs[:, 0], w, len(q)) + np.bincount(pairs[:, 1], w, len(q))
        top = np.full(len(q), -np.inf)
        np.maximum.at(top, pairs[:, 0], weight[pairs[:, 1]])
        np.maximum.at(top, pairs[:, 1], weight[pairs[:, 0]])
        cand = np.flatnonzero(alive & (weight > top))
        cand = cand[np.argsort(-weight[cand], kind="stable")][: int(alive.sum()) - n]
        alive[cand] = False
    return chosen[alive]


# -- helpers ------------------------------------------------------------------------
def _check_closed(faces: np.ndarray, name: str) -> None:
    """Every edge in exactly two faces, once in each direction (closed, consistent winding)."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key_dir = np.sort(e[:, 0] * (faces.max() + 1) + e[:, 1])  # sorts: np.unique hashes, 30x slower here
    if np.any(key_dir[1:] == key_dir[:-1]):
        raise BustError(f"{name}: the mesh is non-manifold or inconsistently wound")
    und = np.sort(e, axis=1)
    key = np.sort(und[:, 0] * (faces.max() + 1) + und[:, 1])
    # every undirected edge exactly twice: sorted keys in equal pairs, each pair above the last
    if key.size % 2 or np.any(key[0::2] != key[1::2]) or np.any(key[2::2] == key[1:-1:2]):
        _, counts = np.unique(key, return_counts=True)
        raise BustError(f"{name}: the mesh is not watertight ({int(np.sum(counts != 2))} open edges)")


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _sdf_box(vertices: np.ndarray, margin: int = 3) -> Box:
    """A box of FULL cells on the FULL lattice: the mesh bounds plus ``margin`` cells,
    clipped to the FULL box plus ``margin`` cells."""
    n = np.asarray(FULL.shape)
    lo = np.floor((vertices.min(axis=0) - FULL.lo) / FULL.cell).astype(int) - margin
    hi = np.ceil((vertices.max(axis=0) - FULL.lo) / FULL.cell).astype(int) + margin
    lo, hi = np.maximum(lo, -margin), np.minimum(hi, n + margin)
    if np.any(hi <= lo):
        raise BustError("the bust lies outside the canonical box")
    origin = FULL.lo + lo * FULL.cell
    return Box(tuple(float(o) for o in origin), FULL.cell, tuple(int(s) for s in hi - lo))


def _centre_span(box: Box) -> tuple[np.ndarray, np.ndarray]:
    """World bounds of the box's cell centres (where trilinear sampling is exact)."""
    D, H, W = box.grid_shape
    ends = box.grid_to_world(np.array([[0.0, 0.0, 0.0], [D - 1.0, H - 1.0, W - 1.0]]))
    return ends.min(axis=0), ends.max(axis=0)


@functools.cache
def _default_bust() -> Bust:
    from hairsketch.core.bust_shape import CACHE_PATH, build_bust_mesh

    if CACHE_PATH.is_file():
        data = np.load(CACHE_PATH)
        return Bust(data["vertices"], data["faces"], name="default bust")
    v, f = build_bust_mesh()
    return Bust(v, f, name="default bust")
