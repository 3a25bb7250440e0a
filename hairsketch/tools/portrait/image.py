"""Reading a photo safely: the pixel limits, grey and alpha, and the working size.

A photo comes as a path, encoded bytes, or an array. Its header is read
before its pixels, so that an image of more than :data:`MAX_PIXELS` pixels
is refused without being decoded; one smaller than :data:`MIN_SIDE` on a
side is refused too (no face can be found in it). Grey images become RGB,
an alpha channel is composited over white, and a photo larger than
:data:`WORK_SIDE` on its longer side is downscaled to it (area filter)
before anything else looks at it.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from hairsketch.tools.portrait import PortraitError

__all__ = ["MAX_PIXELS", "MIN_SIDE", "WORK_SIDE", "read_photo", "photo_bytes", "as_rgb"]

#: The most pixels a photo may have (a 50-megapixel camera's); bigger ones are refused unread.
MAX_PIXELS = 50_000_000
#: The shortest side a photo may have.
MIN_SIDE = 32
#: Longer photos are downscaled to this many pixels on their longer side first.
WORK_SIDE = 1600


def _check_size(w: int, h: int, source: str) -> None:
    if w * h > MAX_PIXELS:
        raise PortraitError(
            f"{source}: the photo is {w} x {h} pixels, more than the limit of {MAX_PIXELS // 10**6} "
            "megapixels; downscale it first"
        )
    if min(w, h) < MIN_SIDE:
        raise PortraitError(
            f"{source}: the photo is {w} x {h} pixels; a portrait needs at least {MIN_SIDE} on each side"
        )


def photo_bytes(source: str | os.PathLike | bytes) -> bytes:
    """The encoded bytes of a photo given as a path or bytes (what a session records)."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source)
    path = Path(source)
    try:
        return path.read_bytes()
    except OSError as e:
        raise PortraitError(f"{path}: cannot read the photo ({e.strerror or e})") from None


def read_photo(source, name: str | None = None) -> np.ndarray:
    """A photo (path, encoded bytes or array) as (H, W, 3) uint8 RGB, at most WORK_SIDE on a side.

    Raises :class:`PortraitError` for a file that is not an image, or one
    outside the pixel limits (module doc).
    """
    if isinstance(source, np.ndarray):
        return as_rgb(source, name or "the photo")
    from PIL import Image, UnidentifiedImageError

    label = name or (str(source) if not isinstance(source, (bytes, bytearray, memoryview)) else "the photo")
    data = photo_bytes(source)
    try:
        im = Image.open(io.BytesIO(data))
    except Image.DecompressionBombError:
        raise PortraitError(
            f"{label}: the photo has far more than the limit of {MAX_PIXELS // 10**6} megapixels; "
            "downscale it first"
        ) from None
    except (UnidentifiedImageError, OSError, ValueError):
        raise PortraitError(f"{label}: not an image file (PNG, JPEG, ... expected)") from None
    with im:
        w, h = im.size
        _check_size(w, h, label)
        try:
            if max(w, h) > WORK_SIDE:
                im.draft("RGB", (WORK_SIDE, WORK_SIDE))  # JPEG: decode at a reduced scale
                im.thumbnail((WORK_SIDE, WORK_SIDE), Image.Resampling.BOX)
            rgba = im.convert("RGBA") if im.mode in ("RGBA", "LA", "PA", "P") else im.convert("RGB")
        except (OSError, ValueError, SyntaxError) as e:
            raise PortraitError(f"{label}: the image data is damaged ({e})") from None
        return as_rgb(np.asarray(rgba), label)


def as_rgb(image: np.ndarray, source: str = "the photo") -> np.ndarray:
    """(H, W), (H, W, 1|3|4) uint8 or float in [0, 1] -> (H, W, 3) uint8, alpha over white,
    downscaled to WORK_SIDE; raises :class:`PortraitError` for other shapes or sizes."""
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
        raise PortraitError(f"{source}: an image must be (H, W), (H, W, 3) or (H, W, 4), got {a.shape}")
    _check_size(a.shape[1], a.shape[0], source)
    if a.dtype != np.uint8:
        if not np.issubdtype(a.dtype, np.number):
            raise PortraitError(f"{source}: pixels must be numbers, got {a.dtype}")
        a = np.round(np.clip(np.nan_to_num(a.astype(np.float64)), 0.0, 1.0) * 255).astype(np.uint8)
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    elif a.shape[2] == 4:
        alpha = a[..., 3:].astype(np.float32) / 255.0
        a = np.round(a[..., :3] * alpha + 255.0 * (1.0 - alpha)).astype(np.uint8)
    h, w = a.shape[:2]
    if max(h, w) > WORK_SIDE:
        from PIL import Image

        k = WORK_SIDE / max(h, w)
        size = (max(1, round(w * k)), max(1, round(h * k)))
        a = np.asarray(Image.fromarray(a).resize(size, Image.Resampling.BOX))
    return np.ascontiguousarray(a)
