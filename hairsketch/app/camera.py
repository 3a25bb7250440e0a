"""An orbit camera for the strand view: pure numpy, no GL.

Conventions
-----------
* World frame: the canonical bust frame (y up, the face looks toward +z).
* ``yaw`` turns the eye about the world y axis, ``pitch`` lifts it (degrees);
  ``yaw = pitch = 0`` puts the eye on the +z side of the target, looking
  toward -z: the front view of the face. Positive yaw moves the eye toward +x
  (the head turns to show its left side, the viewer's right); positive pitch
  moves the eye up (looking down on the head).
* Matrices are (4, 4) float32 in the mathematical convention, acting on
  column vectors: ``clip = projection @ view @ [x, y, z, 1]``. GL reads
  uniforms column-major, so upload ``gl_bytes(m)`` (= ``m.T`` as bytes).
* Eye space is the usual GL one: the camera at the origin looking down -z,
  x right, y up. The projection maps depth to NDC [-1, 1] (near to far).
* ``fov > 0`` is a perspective camera with that vertical field of view in
  degrees; ``fov == 0`` is orthographic with ``ortho_height`` world units
  visible vertically (the eye distance still sets near/far and the orbit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["OrbitCamera", "gl_bytes", "look_at", "perspective", "orthographic"]

#: Centre of the default bust's head and shoulders, the default orbit target.
DEFAULT_TARGET = (0.0, 1.58, 0.0)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 1.0, 0.0)) -> np.ndarray:
    """(4, 4) float32 world-to-eye matrix of a camera at ``eye`` looking at ``target``.

    eye, target, up : (3,) float; ``up`` must not be parallel to ``target - eye``
    """
    eye, target, up = (np.asarray(a, np.float64) for a in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m.astype(np.float32)


def perspective(fov: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float32 GL perspective projection; ``fov`` vertical, degrees; aspect = width / height."""
    t = 1.0 / math.tan(math.radians(fov) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(np.float32)


def orthographic(height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float32 GL orthographic projection showing ``height`` world units vertically."""
    m = np.eye(4)
    m[0, 0], m[1, 1] = 2 / (height * aspect), 2 / height
    m[2, 2], m[2, 3] = -2 / (far - near), -(far + near) / (far - near)
    return m.astype(np.float32)


def gl_bytes(m: np.ndarray) -> bytes:
    """The column-major float32 bytes GL expects for the (4, 4) matrix ``m``."""
    return np.ascontiguousarray(np.asarray(m, np.float32).T).tobytes()


@dataclass(frozen=True)
class OrbitCamera:
    """A camera orbiting ``target``; every method returns a new camera."""

    target: tuple = DEFAULT_TARGET
    """(3,) the point looked at and orbited, world units."""
    distance: float = 1.35
    """Eye to target, world units (> 0)."""
    yaw: float = 0.0
    """Degrees about world y; 0 = eye in front of the face (+z)."""
    pitch: float = 0.0
    """Degrees of elevation, clamped to [-89, 89]."""
    fov: float = 30.0
    """Vertical field of view in degrees; 0 means orthographic."""
    ortho_height: float = 0.72
    """World units visible vertically when ``fov == 0``."""
    near: float = 0.05
    """Near clip distance from the eye (> 0)."""
    far: float = 10.0
    """Far clip distance from the eye (> near)."""

    def __post_init__(self):
        object.__setattr__(self, "target", tuple(float(v) for v in np.asarray(self.target).reshape(3)))
        if not self.distance > 0:
            raise ValueError(f"camera distance must be > 0, got {self.distance}")
        if not 0 < self.near < self.far:
            raise ValueError(f"camera needs 0 < near < far, got near {self.near}, far {self.far}")
        if not 0 <= self.fov < 180:
            raise ValueError(f"camera fov must be in [0, 180) degrees, got {self.fov}")
        object.__setattr__(self, "pitch", float(np.clip(self.pitch, -89.0, 89.0)))

    @property
    def forward(self) -> np.ndarray:
        """(3,) float64 unit vector from the eye toward the target."""
        y, p = math.radians(self.yaw), math.radians(self.pitch)
        return -np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])

    @property
    def eye(self) -> np.ndarray:
        """(3,) float64 eye position."""
        return np.asarray(self.target) - self.distance * self.forward

    def view_matrix(self) -> np.ndarray:
        """(4, 4) float32 world-to-eye matrix."""
        return look_at(self.eye, self.target)

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """(4, 4) float32 eye-to-clip matrix for a viewport of ``aspect`` = width / height."""
        if not aspect > 0:
            raise ValueError(f"aspect must be > 0, got {aspect}")
        if self.fov > 0:
            return perspective(self.fov, aspect, self.near, self.far)
        return orthographic(self.ortho_height, aspect, self.near, self.far)

    def project(self, points: np.ndarray, size) -> np.ndarray:
        """Window coordinates of world ``points`` ((N, 3)) in a ``size`` = (width, height) viewport.

        returns : (N, 3) float64: x right and y down in pixels from the top-left
        corner (pixel ``(i, j)`` covers ``[i, i + 1) x [j, j + 1)``, as in
        ``StrandRenderer.read()``), and NDC depth in [-1, 1] (near to far).
        """
        w, h = (float(v) for v in size)
        p = np.asarray(points, np.float64).reshape(-1, 3)
        m = self.projection_matrix(w / h).astype(np.float64) @ self.view_matrix().astype(np.float64)
        clip = np.column_stack([p, np.ones(len(p))]) @ m.T
        ndc = clip[:, :3] / clip[:, 3:4]
        return np.column_stack([(ndc[:, 0] + 1) / 2 * w, (1 - ndc[:, 1]) / 2 * h, ndc[:, 2]])

    def visible_height(self) -> float:
        """World units seen vertically at the target's distance."""
        if self.fov > 0:
            return 2 * self.distance * math.tan(math.radians(self.fov) / 2)
        return self.ortho_height

    def orbit(self, dyaw: float, dpitch: float) -> OrbitCamera:
        """Turn the eye about the target by ``dyaw``, ``dpitch`` degrees (pitch clamps at +-89)."""
        return replace(self, yaw=(self.yaw + dyaw + 180.0) % 360.0 - 180.0, pitch=self.pitch + dpitch)

    def zoom(self, factor: float) -> OrbitCamera:
        """Move closer by ``factor`` (> 1 zooms in, < 1 out): distance and ortho height divide by it."""
        if not factor > 0:
            raise ValueError(f"zoom factor must be > 0, got {factor}")
        d = self.distance / factor
        return replace(self, distance=d, ortho_height=self.ortho_height / factor, near=min(self.near, d / 4))

    def zoom_toward(self, factor: float, x: float, y: float, size) -> OrbitCamera:
        """:meth:`zoom` keeping the point under window pixel (``x``, ``y``) (y down) of a
        ``size`` = (width, height) viewport where it is: the target slides toward it.

        The point is taken on the plane through the target facing the eye.
        """
        w, h = (max(float(v), 1.0) for v in size)
        ndc_x, ndc_y = 2.0 * x / w - 1.0, 1.0 - 2.0 * y / h
        m = self.view_matrix().astype(np.float64)
        half = self.visible_height() / 2
        p = np.asarray(self.target) + half * (ndc_x * (w / h) * m[0, :3] + ndc_y * m[1, :3])
        zoomed = self.zoom(factor)
        target = np.asarray(self.target) + (p - np.asarray(self.target)) * (1.0 - 1.0 / factor)
        return replace(zoomed, target=target)

    def pan(self, dx: float, dy: float) -> OrbitCamera:
        """Slide target and eye sideways: ``dx``, ``dy`` in visible heights (dx right, dy up on screen).

        A viewer passes mouse pixels divided by the viewport height, so the
        scene follows the mouse.
        """
        m = self.view_matrix().astype(np.float64)
        right, up = m[0, :3], m[1, :3]
        h = self.visible_height()
        return replace(self, target=np.asarray(self.target) - h * (dx * right + dy * up))

    def fit(self, bounds: np.ndarray, margin: float = 1.1) -> OrbitCamera:
        """Aim at the box ``bounds`` ((2, 3): min, max corners) and back off until it fits.

        The box's bounding sphere (times ``margin``) fills the vertical field
        of view; orientation and fov are kept, near/far bracket the sphere.
        """
        b = np.asarray(bounds, np.float64).reshape(2, 3)
        if not np.all(np.isfinite(b)) or np.any(b[1] < b[0]):
            raise ValueError(f"fit needs finite bounds with min <= max, got {b.tolist()}")
        centre = b.mean(axis=0)
        r = max(float(np.linalg.norm(b[1] - b[0])) / 2 * margin, 1e-6)
        if self.fov > 0:
            d = r / math.sin(math.radians(self.fov) / 2)
        else:
            d = 3 * r
        near = max(d - 2 * r, d * 1e-3)
        return replace(self, target=centre, distance=d, ortho_height=2 * r, near=near, far=d + 2 * r)
