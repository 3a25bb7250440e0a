"""Image helpers: map arrays to displayable RGB and write PNG files atomically."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hairsketch.fileio import atomic_write

__all__ = [
    "orientation_to_rgb",
    "mask_to_rgb",
    "depth_to_rgb",
    "side_by_side",
    "tint",
    "save_png",
    "load_rgb",
]


def orientation_to_rgb(orientation: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """2D directions to the project's PNG encoding: [-1, 1] -> [0, 255] in R and G.

    orientation : (2, H, W) float, world x right and y up
    mask : (H, W) bool or None; pixels outside it are black
    returns : (H, W, 3) uint8, blue channel 0
    """
    o = np.asarray(orientation, dtype=np.float32)
    rgb = np.zeros(o.shape[1:] + (3,), np.uint8)
    rgb[..., :2] = np.round((np.clip(o, -1, 1).transpose(1, 2, 0) + 1.0) * 127.5).astype(np.uint8)
    if mask is None:
        mask = np.any(o != 0, axis=0)
    rgb[~np.asarray(mask, bool)] = 0
    return rgb


def mask_to_rgb(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool to (H, W, 3) uint8, white where set."""
    m = np.asarray(mask, bool)
    return np.repeat((m * 255).astype(np.uint8)[..., None], 3, axis=2)


def depth_to_rgb(depth: np.ndarray) -> np.ndarray:
    """(H, W) float in [0, 1] (0 = no hit) to grey (H, W, 3) uint8."""
    d = np.clip(np.asarray(depth, np.float32), 0, 1)
    return np.repeat(np.round(d * 255).astype(np.uint8)[..., None], 3, axis=2)


def tint(image: np.ndarray, mask: np.ndarray, color, weight: float = 0.65) -> np.ndarray:
    """image (H, W, 3) uint8, mask (h, w) bool with H a multiple of h -> the image with the mask's
    pixels (each a block of H / h pixels) blended toward ``color`` by ``weight``."""
    k = image.shape[0] // mask.shape[0]
    m = np.kron(np.asarray(mask, bool), np.ones((k, k), bool))
    out = image.astype(np.float32)
    out[m] = (1.0 - weight) * out[m] + weight * np.asarray(color, np.float32)
    return out.astype(np.uint8)


def side_by_side(
    images: list[np.ndarray], labels: list[str] | None = None, scale: int = 1, pad: int = 6
) -> np.ndarray:
    """Tile (H, W, 3) uint8 images left to right on a dark background, with optional captions."""
    from PIL import Image, ImageDraw

    tiles = [np.kron(np.asarray(im, np.uint8), np.ones((scale, scale, 1), np.uint8)) for im in images]
    h = max(t.shape[0] for t in tiles)
    caption = 16 if labels else 0
    w = sum(t.shape[1] for t in tiles) + pad * (len(tiles) + 1)
    out = np.full((h + 2 * pad + caption, w, 3), 28, np.uint8)
    x = pad
    for t in tiles:
        out[pad + caption : pad + caption + t.shape[0], x : x + t.shape[1]] = t
        x += t.shape[1] + pad
    if labels:
        img = Image.fromarray(out)
        draw = ImageDraw.Draw(img)
        x = pad
        for t, label in zip(tiles, labels, strict=False):
            draw.text((x + 2, pad), label, fill=(220, 220, 220))
            x += t.shape[1] + pad
        out = np.asarray(img)
    return out


def save_png(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write an (H, W) or (H, W, 3|4) uint8 image as PNG, atomically (temp file, then rename)."""
    from PIL import Image

    path = Path(path)
    a = np.asarray(image)
    if a.dtype != np.uint8:
        raise ValueError(f"save_png needs uint8 pixels, got {a.dtype}")
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda f: Image.fromarray(a).save(f, format="PNG"))


def load_rgb(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as (H, W, 3) uint8."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))
