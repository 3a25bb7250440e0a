"""The canonical bust frame: the volume box, views, and every coordinate conversion.

This module is the single owner of the arithmetic between the four spaces of
hairsketch (see docs/CONVENTIONS.md):

- **world**: the USC-HairSalon bust frame, y up, the face toward +z.
- **grid**: continuous array coordinates ``(d, h, w)`` of a field of shape
  ``(3, D, H, W)``; integer values are cell centres. ``d`` grows with z
  (back to front, toward the camera), ``h`` grows downward (``h = 0`` is the
  top row, at ``y_max``), ``w`` grows with x.
- **pixel**: continuous image coordinates ``(u, v)`` of an image of size
  ``(W, H)``, origin at the top-left corner of the top-left pixel, ``v`` down;
  pixel ``(c, r)`` covers ``[c, c + 1) x [r, r + 1)``.
- **view**: a rotation of hair and bust together about the box centre; the
  camera never moves.

Nothing else in the package converts between these spaces by hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Box",
    "View",
    "FULL",
    "HALF",
    "IMAGE_SIZE",
    "box_for",
    "rotation_matrix",
]

#: The side of every network image (orientation map, mask, depth, sketch map).
IMAGE_SIZE = 128


@dataclass(frozen=True)
class Box:
    """The hair volume: an axis-aligned box divided into cubic cells.

    ``shape`` is ``(nx, ny, nz)`` in world axis order; arrays over the box are
    laid out ``(D, H, W) = (nz, ny, nx)``.
    """

    origin: tuple[float, float, float] = (-0.3700396, 1.22352, -0.261034)
    cell: float = 0.00567194
    shape: tuple[int, int, int] = (128, 128, 96)

    # -- derived geometry -------------------------------------------------
    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """``(D, H, W)``, the shape of one channel of a field array."""
        nx, ny, nz = self.shape
        return (nz, ny, nx)

    @property
    def lo(self) -> np.ndarray:
        """(3,) float64 minimum corner."""
        return np.asarray(self.origin, dtype=np.float64)

    @property
    def hi(self) -> np.ndarray:
        """(3,) float64 maximum corner."""
        return self.lo + self.cell * np.asarray(self.shape, dtype=np.float64)

    @property
    def center(self) -> np.ndarray:
        """(3,) float64 box centre, the pivot of every view rotation."""
        return 0.5 * (self.lo + self.hi)

    def half(self) -> Box:
        """The same box with half as many cells along each axis."""
        return Box(self.origin, self.cell * 2.0, tuple(s // 2 for s in self.shape))

    # -- world <-> grid ---------------------------------------------------
    def world_to_grid(self, points: np.ndarray) -> np.ndarray:
        """World points to continuous grid coordinates.

        points : (..., 3) float, world x, y, z
        returns : (..., 3) float64, grid d, h, w (cell centres at integers)
        """
        p = np.asarray(points, dtype=np.float64)
        lo, hi, c = self.lo, self.hi, self.cell
        d = (p[..., 2] - lo[2]) / c - 0.5
        h = (hi[1] - p[..., 1]) / c - 0.5
        w = (p[..., 0] - lo[0]) / c - 0.5
        return np.stack([d, h, w], axis=-1)

    def grid_to_world(self, grid: np.ndarray) -> np.ndarray:
        """Continuous grid coordinates ``(d, h, w)`` to world points (..., 3)."""
        g = np.asarray(grid, dtype=np.float64)
        lo, hi, c = self.lo, self.hi, self.cell
        x = lo[0] + (g[..., 2] + 0.5) * c
        y = hi[1] - (g[..., 1] + 0.5) * c
        z = lo[2] + (g[..., 0] + 0.5) * c
        return np.stack([x, y, z], axis=-1)

    def world_to_cell(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer cell index ``(..., 3)`` as ``(d, h, w)`` and an inside flag."""
        g = np.floor(self.world_to_grid(points) + 0.5).astype(np.int64)
        inside = np.all((g >= 0) & (g < np.asarray(self.grid_shape)), axis=-1)
        return g, inside

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(...,) bool: the world points lie inside the box (closed at ``lo``)."""
        p = np.asarray(points, dtype=np.float64)
        return np.all((p >= self.lo) & (p < self.hi), axis=-1)

    def cell_centers(self) -> np.ndarray:
        """(D, H, W, 3) float64 world position of every cell centre."""
        D, H, W = self.grid_shape
        dd, hh, ww = np.meshgrid(np.arange(D), np.arange(H), np.arange(W), indexing="ij")
        return self.grid_to_world(np.stack([dd, hh, ww], axis=-1))

    # -- world <-> image pixels --------------------------------------------
    def world_to_pixel(self, points: np.ndarray, size: int = IMAGE_SIZE) -> np.ndarray:
        """Orthographic projection of world points onto the box's x-y face.

        points : (..., 3) float
        size : image side in pixels; the image spans the box's x and y extent
        returns : (..., 2) float64 pixel ``(u, v)``; ``v`` grows downward
        """
        p = np.asarray(points, dtype=np.float64)
        px = self._pixel_size(size)
        u = (p[..., 0] - self.lo[0]) / px
        v = (self.hi[1] - p[..., 1]) / px
        return np.stack([u, v], axis=-1)

    def pixel_to_world_xy(self, pixels: np.ndarray, size: int = IMAGE_SIZE) -> np.ndarray:
        """Pixel ``(u, v)`` (..., 2) to world ``(x, y)`` (..., 2)."""
        q = np.asarray(pixels, dtype=np.float64)
        px = self._pixel_size(size)
        return np.stack([self.lo[0] + q[..., 0] * px, self.hi[1] - q[..., 1] * px], axis=-1)

    def pixel_centers(self, size: int = IMAGE_SIZE) -> np.ndarray:
        """(size, size, 2) float64 world ``(x, y)`` of each pixel centre, row-major."""
        r, c = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5, indexing="ij")
        return self.pixel_to_world_xy(np.stack([c, r], axis=-1), size)

    def normalize_depth(self, z: np.ndarray) -> np.ndarray:
        """World z to the paper's normalized depth ``(z - z_min) / (z_max - z_min)``."""
        return (np.asarray(z, dtype=np.float64) - self.lo[2]) / (self.hi[2] - self.lo[2])

    def _pixel_size(self, size: int) -> float:
        nx, ny, _ = self.shape
        if nx != ny:
            raise ValueError(f"images need a square x-y face, box has {nx} x {ny} cells")
        return self.cell * nx / size


#: The full-resolution volume, 128 x 128 x 96 cells.
FULL = Box()
#: The half-resolution twin, 64 x 64 x 48 cells over the same box.
HALF = FULL.half()


def box_for(scale: str) -> Box:
    """The box for ``"full"`` or ``"half"``."""
    try:
        return {"full": FULL, "half": HALF}[scale]
    except KeyError:
        raise ValueError(f"scale must be 'full' or 'half', got {scale!r}") from None


def box_for_grid(grid_shape: tuple[int, ...]) -> Box:
    """The canonical box whose field arrays have ``grid_shape`` ``(D, H, W)``."""
    for box in (FULL, HALF):
        if tuple(grid_shape) == box.grid_shape:
            return box
    raise ValueError(
        f"field grid {tuple(grid_shape)} is neither full {FULL.grid_shape} nor half {HALF.grid_shape}"
    )


def rotation_matrix(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """(3, 3) float64 view rotation ``R = Rz(roll) @ Rx(pitch) @ Ry(yaw)``, degrees.

    Each elementary rotation is right-handed about its world axis, and yaw is
    applied first. ``yaw = 90`` turns the face (+z) toward +x, so the camera
    sees the bust's left side (its left ear is on +x).
    """
    a, b, c = np.radians([yaw, pitch, roll])
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ rx @ ry


@dataclass(frozen=True)
class View:
    """A view: hair and bust rotated together about the box centre (degrees)."""

    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) float64 rotation, see :func:`rotation_matrix`."""
        return rotation_matrix(self.yaw, self.pitch, self.roll)

    @property
    def is_identity(self) -> bool:
        return self.yaw == 0.0 and self.pitch == 0.0 and self.roll == 0.0

    def apply(self, points: np.ndarray, box: Box = FULL) -> np.ndarray:
        """Rotate world points (..., 3) into this view about the box centre.

        float32 input stays float32 (one fused pass, for big strand sets);
        anything else is computed in float64.
        """
        return _affine(points, self.matrix, box.center)

    def unapply(self, points: np.ndarray, box: Box = FULL) -> np.ndarray:
        """Inverse of :meth:`apply`: view points back to the canonical frame."""
        return _affine(points, self.matrix.T, box.center)

    def apply_dirs(self, dirs: np.ndarray) -> np.ndarray:
        """Rotate direction vectors (..., 3); no translation."""
        return np.asarray(dirs, dtype=np.float64) @ self.matrix.T

    def unapply_dirs(self, dirs: np.ndarray) -> np.ndarray:
        return np.asarray(dirs, dtype=np.float64) @ self.matrix

    def to_dict(self) -> dict[str, float]:
        return {"yaw": float(self.yaw), "pitch": float(self.pitch), "roll": float(self.roll)}

    @classmethod
    def from_dict(cls, d: dict) -> View:
        if not isinstance(d, dict):
            raise ValueError(f"a view must be a mapping with yaw, pitch, roll; got {type(d).__name__}")
        unknown = set(d) - {"yaw", "pitch", "roll"}
        if unknown:
            raise ValueError(f"unknown view keys: {sorted(unknown)}")
        vals = {}
        for k in ("yaw", "pitch", "roll"):
            v = d.get(k, 0.0)
            try:
                ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(float(v))
            except OverflowError:  # an int too large for a float (400 digits)
                ok = False
            if not ok:
                from hairsketch.limits import brief

                raise ValueError(f"view {k} must be a finite number, got {brief(v)}")
            vals[k] = float(v)
        return cls(**vals)

    @classmethod
    def parse(cls, text: str) -> View:
        """Parse ``"yaw,pitch,roll"`` (degrees); missing trailing values are 0."""
        parts = [p for p in str(text).replace(" ", "").split(",") if p != ""]
        if not 1 <= len(parts) <= 3:
            raise ValueError(f"a view is 'yaw,pitch,roll' in degrees, got {text!r}")
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"a view is 'yaw,pitch,roll' in degrees, got {text!r}") from None
        if not all(np.isfinite(vals)):
            raise ValueError(f"view angles must be finite, got {text!r}")
        return cls(*vals)


def _affine(points: np.ndarray, m: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``(p - c) @ m.T + c`` as ``p @ m.T + (c - m c)``, keeping float32 input in float32."""
    p = np.asarray(points)
    dt = np.float32 if p.dtype == np.float32 else np.float64
    p = p.astype(dt, copy=False)
    out = p @ m.T.astype(dt)
    out += (c - m @ c).astype(dt)
    return out


def pixel_to_world_dirs(dirs: np.ndarray) -> np.ndarray:
    """2D directions from pixel axes ``(du, dv)`` (v down) to world ``(x, y)`` (y up).

    dirs : (..., 2) float; returns (..., 2) float64. Zero stays +0.0.
    """
    d = np.asarray(dirs, dtype=np.float64)
    return np.stack([d[..., 0], 0.0 - d[..., 1]], axis=-1)


def world_to_pixel_dirs(dirs: np.ndarray) -> np.ndarray:
    """2D directions from world ``(x, y)`` (y up) to pixel axes ``(du, dv)`` (v down)."""
    return pixel_to_world_dirs(dirs)
