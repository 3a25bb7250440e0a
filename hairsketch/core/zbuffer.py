"""A vectorized CPU triangle rasterizer: z-buffer, face ids, barycentrics.

The camera sits at +z and looks toward -z (orthographic, the frame's image
convention), so the nearest surface of a pixel is the one with the largest
world z. Coverage follows an edge-ownership (top-left style) rule evaluated
from each edge's canonical vertex order, so two triangles sharing an edge
never both claim, nor both miss, a sample on that edge; this makes
:func:`mesh_fragments` exact enough for ray-parity inside tests.

The core kernel works in *lattice* coordinates: sample ``(row, col)`` sits at
``(x, y) = (col, row)``. Image pixels have their centres at half-integer
pixel coordinates (see ``Box.world_to_pixel``), hence the ``- 0.5`` below.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hairsketch.core.frame import FULL, Box

__all__ = ["Raster", "mesh_fragments", "rasterize_mesh", "interpolate"]

#: Candidate samples tested per chunk; bounds peak memory (about 0.5 GB at 2**22).
_CHUNK = 1 << 21


class Raster(NamedTuple):
    """The result of :func:`rasterize_mesh` (unpacks as ``z, face_id, bary``).

    z : (size, size) float64 world z of the nearest surface, -inf where empty
    face_id : (size, size) int64 face index, -1 where empty
    bary : (size, size, 3) float64 barycentric weights of the face's vertices, 0 where empty
    """

    z: np.ndarray
    face_id: np.ndarray
    bary: np.ndarray


def mesh_fragments(
    xy: np.ndarray, depth: np.ndarray, faces: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every (triangle, sample) coverage pair of a mesh on an integer lattice.

    xy : (V, 2) float, vertex lattice coordinates (col, row); samples sit at integers
    depth : (V,) float, a per-vertex value interpolated to each fragment (e.g. z)
    faces : (F, 3) int vertex indices
    width, height : lattice size; samples ``0 <= col < width``, ``0 <= row < height``
    returns : ``(sample (K,) int64 flat index row * width + col, face (K,) int64,
      depth (K,) float64, bary (K, 3) float64)``; no depth test, back faces included
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    depth = np.asarray(depth, dtype=np.float64).reshape(-1)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)))
    if len(faces) == 0 or width <= 0 or height <= 0:
        return empty
    tri = xy[faces]  # (F, 3, 2)
    lo = np.ceil(tri.min(axis=1)).astype(np.int64)
    hi = np.floor(tri.max(axis=1)).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [width - 1, height - 1])
    nx, ny = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    signed = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    count = np.where((nx > 0) & (ny > 0) & (signed != 0), nx * ny, 0)
    keep = np.flatnonzero(count)
    if keep.size == 0:
        return empty
    coef, own = _edge_equations(xy, faces, signed < 0)
    ends = np.cumsum(count[keep])
    out = []
    start = 0
    while start < keep.size:
        base = ends[start - 1] if start else 0
        stop = max(int(np.searchsorted(ends, base + _CHUNK, side="right")), start + 1)
        fids = keep[start:stop]
        out.append(_chunk_fragments(fids, lo, nx, count[fids], coef, own, faces, depth, width))
        start = stop
    return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))


def _edge_equations(xy, faces, flipped):
    """Per-face edge functions ``e = A x + B y + C`` (F, 3, 3) and edge ownership (F, 3).

    Edge k is opposite vertex k. Each edge is evaluated from its lower vertex
    index, so triangles sharing an edge get exactly negated functions; faces
    are oriented so that inside means all ``e >= 0``.
    """
    coef = np.empty((len(faces), 3, 3))
    own = np.empty((len(faces), 3), dtype=bool)
    for k in range(3):
        i, j = faces[:, (k + 1) % 3], faces[:, (k + 2) % 3]
        swap = i > j
        a, b = np.where(swap, j, i), np.where(swap, i, j)
        ax, ay = xy[a, 0], xy[a, 1]
        dx, dy = xy[b, 0] - ax, xy[b, 1] - ay
        sign = np.where(swap ^ flipped, -1.0, 1.0)
        coef[:, k, 0] = -sign * dy
        coef[:, k, 1] = sign * dx
        coef[:, k, 2] = sign * (dy * ax - dx * ay)
        # a sample exactly on an edge belongs to one side: antisymmetric in direction
        own[:, k] = ((dy > 0) | ((dy == 0) & (dx < 0))) ^ swap ^ flipped
    return coef, own


def _chunk_fragments(fids, lo, nx, n, coef, own, faces, depth, width):
    face = np.repeat(fids, n)
    local = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    w = nx[face]
    col = lo[face, 0] + local % w
    row = lo[face, 1] + local // w
    c = coef[face]
    e = c[:, :, 0] * col[:, None] + c[:, :, 1] * row[:, None] + c[:, :, 2]
    inside = np.all((e > 0) | ((e == 0) & own[face]), axis=1)
    e, face = e[inside], face[inside]
    bary = e / e.sum(axis=1, keepdims=True)
    z = np.einsum("nk,nk->n", bary, depth[faces[face]])
    return row[inside] * width + col[inside], face, z, bary


def rasterize_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    size: int,
    box: Box = FULL,
    cull_backfaces: bool = False,
) -> Raster:
    """Z-buffer a triangle mesh into a ``size`` x ``size`` image of ``box``'s x-y face.

    vertices : (V, 3) float, world positions already in the view
    faces : (F, 3) int
    size : image side in pixels
    cull_backfaces : skip faces whose normal points away from the camera (+z);
      only valid for closed meshes with outward winding
    returns : :class:`Raster` ``(z, face_id, bary)``; the nearest surface is the
      largest z (camera at +z looking toward -z)
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"image size must be a positive integer, got {size!r}")
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ValueError("faces index vertices that do not exist")
    if cull_backfaces and len(faces):
        v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
        nz = (v1[:, 0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1]) - (v1[:, 1] - v0[:, 1]) * (v2[:, 0] - v0[:, 0])
        faces = faces[nz > 0]
        keep_ids = np.flatnonzero(nz > 0)
    else:
        keep_ids = None
    # pixel centres are at half-integer pixel coordinates; the kernel samples integers
    lattice = box.world_to_pixel(vertices, size) - 0.5
    sample, face, z, bary = mesh_fragments(lattice, vertices[:, 2], faces, size, size)
    n = size * size
    zbuf = np.full(n, -np.inf)
    np.maximum.at(zbuf, sample, z)
    win = z >= zbuf[sample]
    face_id = np.full(n, -1, dtype=np.int64)
    bary_img = np.zeros((n, 3))
    fw = face[win] if keep_ids is None else keep_ids[face[win]]
    face_id[sample[win]] = fw
    bary_img[sample[win]] = bary[win]
    return Raster(zbuf.reshape(size, size), face_id.reshape(size, size), bary_img.reshape(size, size, 3))


def interpolate(raster: Raster, faces: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Barycentric interpolation of per-vertex values over a raster.

    raster : from :func:`rasterize_mesh` with the same ``faces``
    faces : (F, 3) int
    values : (V, C) or (V,) float per-vertex attribute (e.g. normals)
    returns : (size, size, C) or (size, size) float64, 0 where empty
    """
    values = np.asarray(values, dtype=np.float64)
    flat = values.reshape(len(values), -1)
    fid = raster.face_id
    hit = fid >= 0
    out = np.zeros(fid.shape + (flat.shape[1],))
    tri = np.asarray(faces, dtype=np.int64)[fid[hit]]  # (K, 3)
    out[hit] = np.einsum("nk,nkc->nc", raster.bary[hit], flat[tri])
    return out.reshape(fid.shape + values.shape[1:])
