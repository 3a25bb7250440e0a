"""The procedural bust: an analytic signed distance function and its mesh.

The bust is a smooth union of simple primitives (ellipsoids, capsules) in
the canonical frame (y up, the face toward +z, USC-HairSalon units), shaped
like a neutral sculpting base bust: cranium, a face with brow ridge, closed
eyes, nose, lips and chin, ears, a neck, shoulders with the upper arms, and
the upper torso, cut flat just above the bottom of the canonical box.

:func:`bust_sdf` is the analytic field (negative inside; an approximate
distance, exact only on its zero level set). :func:`build_bust_mesh` meshes
it with :func:`~hairsketch.core.mesher.surface_nets` and snaps every vertex
onto the zero level set; ``hairsketch/data/bust.npz`` is its cached output,
rebuilt by ``python -m hairsketch.core.bust_shape``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hairsketch.core.frame import FULL
from hairsketch.core.mesher import surface_nets

__all__ = ["bust_sdf", "build_bust_mesh", "CACHE_PATH", "CUT_Y"]

#: Where the cached default mesh lives.
CACHE_PATH = Path(__file__).resolve().parent.parent / "data" / "bust.npz"
#: The flat bottom of the torso, half a cell above the box floor.
CUT_Y = float(FULL.lo[1] + 0.5 * FULL.cell)


# -- primitives (p : (N, 3) float64 -> (N,) float64, negative inside) ---------
def _ellipsoid(p, c, r, rot=None):
    q = p - np.asarray(c)
    if rot is not None:
        q = q @ rot  # rot's columns are the ellipsoid's axes in world space
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    a, b, c = r
    k0 = np.sqrt((x / a) ** 2 + (y / b) ** 2 + (z / c) ** 2)
    k1 = np.sqrt((x / (a * a)) ** 2 + (y / (b * b)) ** 2 + (z / (c * c)) ** 2)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)


def _capsule(p, a, b, ra, rb=None, scale=(1.0, 1.0, 1.0)):
    """A round cone from ``a`` (radius ``ra``) to ``b`` (``rb``), optionally squashed per axis."""
    s = np.asarray(scale, dtype=np.float64)
    a, b = np.asarray(a) / s, np.asarray(b) / s
    q = p / s
    ab = b - a
    qa = q - a
    t = np.clip(qa @ (ab / (ab @ ab)), 0.0, 1.0)
    rb = ra if rb is None else rb
    e = qa - t[:, None] * ab
    d = np.sqrt(e[:, 0] ** 2 + e[:, 1] ** 2 + e[:, 2] ** 2) - (ra + t * (rb - ra))
    return d * s.min()


def _smin(a, b, k):
    """Polynomial smooth minimum (union) with blend radius ``k``."""
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


def _smax(a, b, k):
    """Smooth maximum (intersection, or subtraction with ``-b``)."""
    return -_smin(-a, -b, k)


def _rot(ax, ay=0.0, az=0.0):
    """(3, 3) rotation by degrees about x, then y, then z (columns: rotated axes)."""
    a, b, c = np.radians([ax, ay, az])
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _mirror(p):
    """Fold x onto its absolute value, for features symmetric about x = 0."""
    return np.column_stack([np.abs(p[:, 0]), p[:, 1], p[:, 2]])


# -- the bust ------------------------------------------------------------------
def _head(p):
    m = _mirror(p)
    d = _ellipsoid(p, (0, 1.775, -0.0095), (0.089, 0.108, 0.107))  # cranium
    d = _smin(d, _ellipsoid(p, (0, 1.797, -0.0215), (0.088, 0.086, 0.095)), 0.02)  # parietal vault
    d = _smin(d, _ellipsoid(p, (0, 1.795, 0.025), (0.073, 0.068, 0.080)), 0.03)  # forehead
    d = _smin(d, _ellipsoid(p, (0, 1.718, 0.030), (0.066, 0.055, 0.070)), 0.035)  # midface
    lower = _capsule(p, (0, 1.695, 0.022), (0, 1.626, 0.056), 0.062, 0.036, scale=(1.0, 1.0, 1.05))
    d = _smin(d, lower, 0.035)
    d = _smin(d, _ellipsoid(p, (0, 1.615, 0.072), (0.024, 0.020, 0.024)), 0.02)  # chin
    d = _smin(d, _ellipsoid(m, (0.045, 1.685, 0.052), (0.03, 0.03, 0.03)), 0.03)  # cheeks
    jaw = _capsule(m, (0.072, 1.695, -0.022), (0.060, 1.634, -0.004), 0.014, 0.012)
    jaw = _smin(jaw, _capsule(m, (0.060, 1.634, -0.004), (0.022, 1.604, 0.064), 0.012, 0.011), 0.01)
    d = _smin(d, jaw, 0.025)
    d = _smin(d, _ellipsoid(m, (0.052, 1.727, 0.068), (0.024, 0.014, 0.022)), 0.03)  # cheekbones
    d = _smin(d, _capsule(m, (0.0, 1.769, 0.099), (0.048, 1.767, 0.085), 0.009), 0.02)  # brow
    d = _smax(d, -_ellipsoid(m, (0.032, 1.745, 0.106), (0.018, 0.011, 0.012)), 0.015)  # sockets
    d = _smin(d, _ellipsoid(m, (0.032, 1.744, 0.087), (0.017, 0.012, 0.016)), 0.01)  # eyelids
    nose = _capsule(p, (0, 1.756, 0.099), (0, 1.708, 0.122), 0.0065, 0.0105, scale=(0.9, 1, 1))
    nose = _smin(nose, _ellipsoid(p, (0, 1.703, 0.128), (0.0095, 0.0085, 0.009)), 0.01)
    nose = _smin(nose, _ellipsoid(m, (0.011, 1.695, 0.112), (0.0075, 0.006, 0.007)), 0.014)
    d = _smin(d, nose, 0.012)
    d = _smin(d, _ellipsoid(p, (0, 1.662, 0.058), (0.036, 0.040, 0.046)), 0.03)  # muzzle
    upper = _ellipsoid(p, (0, 1.668, 0.102), (0.021, 0.006, 0.009))
    lower = _ellipsoid(p, (0, 1.652, 0.099), (0.018, 0.007, 0.009))
    d = _smin(d, _smin(upper, lower, 0.004), 0.01)
    d = _smax(d, -_ellipsoid(p, (0, 1.6595, 0.110), (0.020, 0.0014, 0.010)), 0.002)  # mouth line
    ear = _ellipsoid(m, (0.100, 1.728, -0.014), (0.014, 0.033, 0.020), _rot(-12.0, 0.0, -8.0))
    bowl = _ellipsoid(m, (0.112, 1.722, -0.011), (0.008, 0.019, 0.011), _rot(-12.0, 0.0, -8.0))
    return _smin(d, _smax(ear, -bowl, 0.004), 0.008)


def _neck(p):
    m = _mirror(p)
    d = _capsule(p, (0, 1.46, -0.028), (0, 1.70, -0.012), 0.064, scale=(1.1, 1, 1))
    scm = _capsule(m, (0.066, 1.705, -0.030), (0.018, 1.505, 0.040), 0.012)
    return _smin(d, scm, 0.02)


def _torso(p):
    m = _mirror(p)
    d = _ellipsoid(p, (0, 1.33, -0.015), (0.165, 0.19, 0.10))  # ribcage
    d = _smin(d, _ellipsoid(p, (0, 1.455, -0.035), (0.15, 0.055, 0.075)), 0.05)  # trapezius
    d = _smin(d, _capsule(m, (0.03, 1.465, -0.03), (0.185, 1.445, -0.025), 0.045, 0.04), 0.04)
    d = _smin(d, _ellipsoid(m, (0.194, 1.437, -0.02), (0.040, 0.052, 0.048)), 0.03)  # deltoids
    d = _smin(d, _capsule(m, (0.197, 1.42, -0.025), (0.203, 1.18, -0.03), 0.041, 0.038), 0.02)
    d = _smin(d, _ellipsoid(p, (0, 1.395, 0.03), (0.15, 0.07, 0.07)), 0.05)  # chest plate
    pecs = _ellipsoid(m, (0.065, 1.40, 0.07), (0.07, 0.045, 0.025), _rot(0.0, 0.0, -10.0))
    d = _smin(d, pecs, 0.03)
    d = _smin(d, _capsule(m, (0.016, 1.486, 0.048), (0.155, 1.470, 0.008), 0.010), 0.015)
    d = _smin(d, _ellipsoid(m, (0.085, 1.40, -0.105), (0.065, 0.075, 0.03)), 0.04)  # scapulae
    return d


def bust_sdf(points: np.ndarray) -> np.ndarray:
    """The analytic bust field.

    points : (N, 3) float world
    returns : (N,) float64, negative inside; approximately the distance near the surface
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = _smin(_head(p), _neck(p), 0.03)
    d = _smin(d, _torso(p), 0.04)
    return _smax(d, CUT_Y - p[:, 1], 0.003)


# -- meshing -------------------------------------------------------------------
def _graded_axis(lo, hi, fine_lo, fine_hi, fine, coarse, growth=1.2):
    """Node coordinates: spacing ``fine`` on ``[fine_lo, fine_hi]``, growing to ``coarse`` outside."""
    core = np.linspace(fine_lo, fine_hi, int(np.ceil((fine_hi - fine_lo) / fine)) + 1)
    step = core[1] - core[0]

    def grow(start, end, sign):
        out, x, h = [], start, step
        while sign * (end - x) > 0:
            h = min(h * growth, coarse)
            x = x + sign * h
            out.append(x)
        return out

    left = grow(core[0], lo, -1.0)[::-1]
    right = grow(core[-1], hi, 1.0)
    return np.concatenate([left, core, right])


def _snap(points, lo, hi, iterations=3, eps=1e-5):
    """Newton steps onto the zero level set of :func:`bust_sdf`, kept in each cell."""
    p = points.copy()
    offs = np.eye(3) * eps
    for _ in range(iterations):
        f = bust_sdf(p)
        g = np.stack([(bust_sdf(p + o) - f) / eps for o in offs], axis=1)
        p = p - (f / np.maximum(np.sum(g * g, axis=1), 1e-12))[:, None] * g
        p = np.clip(p, lo, hi)
    return p


def build_bust_mesh(fine: float = 0.0045, coarse: float = 0.012) -> tuple[np.ndarray, np.ndarray]:
    """Mesh the procedural bust (a few seconds): vertices (V, 3) float64, faces (F, 3) int64.

    ``fine`` is the grid spacing around the head, ``coarse`` the largest
    spacing on the torso.
    """
    xs = _graded_axis(-0.31, 0.31, -0.13, 0.13, fine, coarse)
    ys = _graded_axis(CUT_Y - 0.02, 1.91, 1.57, 1.90, fine, coarse)
    zs = _graded_axis(-0.19, 0.18, -0.135, 0.15, fine, coarse)
    grid = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    values = bust_sdf(grid).reshape(len(xs), len(ys), len(zs))
    return surface_nets(values, xs, ys, zs, snap=_snap)


def write_cache(path: Path = CACHE_PATH) -> None:
    """Rebuild the mesh and store it (float32 vertices, int32 faces, compressed)."""
    v, f = build_bust_mesh()
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, vertices=v.astype(np.float32), faces=f.astype(np.int32))


if __name__ == "__main__":
    write_cache()
