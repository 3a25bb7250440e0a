"""World points to the sketch.json pixel frame of a view, and back.

A view rotates hair and bust together about the box centre; the camera sits at
+z looking toward -z, orthographic onto the box's x-y face (``core/frame.py``).
An image of ``image_size = (W, H)`` pixels spans that face, as a sketch does
(``Sketch.scaled_to``): ``u`` runs over the box's x extent in ``W`` pixels,
``v`` down over its y extent in ``H`` pixels. For a square image of side
``size`` this is exactly ``Box.world_to_pixel(view.apply(p), size)``, the
projection the rasterizers (``core/raster.py``, ``core/zbuffer.py``) use, so a
point projected here lands in the pixel the hair maps draw it in.

Depth is the rotated world z, larger = nearer the camera (the z-buffer's rule).
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.frame import FULL, Box, View
from hairsketch.tools.errors import ToolError

__all__ = ["project_points", "unproject", "pixel_scale", "check_image_size", "mask_lookup"]


def check_image_size(image_size, tool: str = "tool") -> tuple[int, int]:
    """``(W, H)`` as two positive ints, or :class:`ToolError`."""
    ok = isinstance(image_size, (tuple, list, np.ndarray)) and len(image_size) == 2
    ints = ok and all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) for s in image_size)
    ok = ints and all(s > 0 for s in image_size)
    if not ok:
        raise ToolError(f"{tool}: image_size must be two positive integers (W, H), got {image_size!r}")
    return int(image_size[0]), int(image_size[1])


def pixel_scale(image_size, box: Box = FULL) -> np.ndarray:
    """(2,) float64 world units per pixel along ``u`` and ``v``."""
    w, h = check_image_size(image_size)
    nx, ny, _ = box.shape
    return np.array([box.cell * nx / w, box.cell * ny / h])


def project_points(
    points, view: View, image_size, box: Box = FULL, *, with_depth: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Project world points into the view's image.

    points : (N, 3) float world points (the bust unrotated)
    view : the view the image shows
    image_size : (W, H) pixels spanning the box's x-y face
    with_depth : False skips the depth (returned as None)
    returns : xy (N, 2) float64 pixel ``(u, v)``, origin top left, ``v`` down;
      depth (N,) float64 rotated world z, larger = nearer the camera
    """
    p = np.asarray(points).reshape(-1, 3)
    s = pixel_scale(image_size, box)
    m, c = view.matrix, box.center
    t = c - m @ c  # view.apply(p) = p @ m.T + t, by columns (no BLAS call: fast on a busy machine)
    x, y, z = (p[:, k].astype(np.float64) for k in range(3))
    xy = np.empty((len(p), 2))
    xy[:, 0] = (x * m[0, 0] + y * m[0, 1] + z * m[0, 2] + (t[0] - box.lo[0])) / s[0]
    xy[:, 1] = ((box.hi[1] - t[1]) - (x * m[1, 0] + y * m[1, 1] + z * m[1, 2])) / s[1]
    if not with_depth:
        return xy, None
    return xy, x * m[2, 0] + y * m[2, 1] + z * m[2, 2] + t[2]


def unproject(xy, depth, view: View, image_size, box: Box = FULL) -> np.ndarray:
    """Inverse of :func:`project_points`.

    xy : (N, 2) float pixel ``(u, v)``; depth : (N,) float rotated world z
    returns : (N, 3) float64 world points
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    depth = np.asarray(depth, dtype=np.float64).reshape(-1)
    if len(depth) != len(xy):
        raise ValueError(f"unproject: {len(xy)} pixels but {len(depth)} depths")
    s = pixel_scale(image_size, box)
    q = np.stack([box.lo[0] + xy[:, 0] * s[0], box.hi[1] - xy[:, 1] * s[1], depth], axis=1)
    return view.unapply(q, box)


def mask_lookup(mask: np.ndarray, xy, off_image: bool = False) -> np.ndarray:
    """(N,) bool: the pixel each point (N, 2) falls in is set in ``mask`` (H, W) (off it: ``off_image``)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    h, w = mask.shape
    c = np.floor(xy).astype(np.int64)
    ok = (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)
    out = np.full(len(xy), off_image, dtype=bool)
    out[ok] = mask[c[ok, 1], c[ok, 0]]
    return out
