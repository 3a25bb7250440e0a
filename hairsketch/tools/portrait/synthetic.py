"""Synthetic portraits with truth: held-out procedural hairstyles rendered on the bust, made to
look like photos, for measuring the portrait path (``hairsketch eval portrait``).

A portrait of style ``(family, seed)`` (seeds from
:data:`~hairsketch.strands.styles.held_out.HELD_OUT_SEED` up, beyond every
training seed) is drawn in the front view by :func:`hairsketch.core.render.render`
at :data:`RENDER_SIZE` px with a skin-coloured bust and a random key light,
composited over a cluttered background (gradient, rectangles, ellipses and
stripe patches in random colours), given a colour cast, a gamma, Gaussian
blur (sigma 0..1.2 px) and noise (sigma 2..8 grey levels), and placed in a
larger photo by a random similarity (scale 0.8..1.6, rotation +-12 degrees,
a shift). The truth is the style's 128 px maps in the front view (bust as
occluder), its field, and the similarity (``frame_to_photo``, 512 px frame
to photo pixels).
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.frame import View
from hairsketch.tools.portrait import require

__all__ = ["RENDER_SIZE", "synthetic_portrait", "clutter"]

RENDER_SIZE = 512


def clutter(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(h, w, 3) float32 in [0, 1]: a gradient with random rectangles, ellipses and stripe patches."""
    cv2 = require("cv2")
    img = np.empty((h, w, 3), np.float32)
    a, b = rng.uniform(0.1, 0.9, 3), rng.uniform(0.1, 0.9, 3)
    ramp = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    img[:] = a * (1 - ramp) + b * ramp
    for _ in range(int(rng.integers(8, 20))):
        c = tuple(float(x) for x in rng.uniform(0, 1, 3))
        x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
        sx, sy = int(rng.integers(w // 20, w // 3)), int(rng.integers(h // 20, h // 3))
        kind = rng.integers(3)
        if kind == 0:
            cv2.rectangle(img, (x0, y0), (x0 + sx, y0 + sy), c, -1)
        elif kind == 1:
            cv2.ellipse(img, (x0, y0), (sx // 2, sy // 2), float(rng.uniform(0, 180)), 0, 360, c, -1)
        else:
            patch = np.zeros((h, w), np.uint8)
            cv2.rectangle(patch, (x0, y0), (x0 + sx, y0 + sy), 1, -1)
            t = rng.uniform(0, np.pi)
            v, u = np.mgrid[0:h, 0:w]
            on = (np.sin((u * np.cos(t) + v * np.sin(t)) * 2 * np.pi / rng.uniform(4, 14)) > 0) & (patch > 0)
            img[on] = c
    return img


def synthetic_portrait(family: str, seed: int, n_strands: int = 10000, photo_seed: int | None = None) -> dict:
    """One synthetic portrait with its truth (module doc).

    returns : {"photo": (H, W, 3) uint8, "frame_to_photo": (2, 3) similarity (512 px frame ->
      photo pixels), "mask": (128, 128) bool, "orientation": (2, 128, 128) float32 (world,
      root to tip), "strands": Strands, "family", "seed"}
    """
    cv2 = require("cv2")
    from hairsketch.core.bust import Bust
    from hairsketch.core.raster import hair_maps
    from hairsketch.core.render import RenderConfig, render
    from hairsketch.strands.styles import generate_style

    rng = np.random.default_rng(seed if photo_seed is None else photo_seed)
    bust = Bust.default()
    strands, _ = generate_style(family, int(seed), n_strands, 100, bust)
    s = RENDER_SIZE
    skin = np.array([0.62, 0.42, 0.32]) * rng.uniform(0.5, 1.25) * rng.uniform(0.9, 1.1, 3)
    light = (rng.uniform(-0.6, 0.6), rng.uniform(0.3, 0.9), rng.uniform(0.4, 0.9))
    cfg = RenderConfig(size=s, bust_color=tuple(np.clip(skin, 0, 1)), background=(0.2, 0.2, 0.2), light=light)
    pic = render(strands, bust, View(), cfg).astype(np.float32) / 255.0
    hair = hair_maps(strands, size=s).mask
    fg = np.isfinite(bust.front_z(View(), s)) | hair
    rng.random()  # a reserved draw: keeps the portraits measured in docs/PORTRAIT.md
    pic = np.where(fg[..., None], pic, clutter(rng, s, s))

    # the photo: a similarity of the frame, clutter around it
    scale, rot = rng.uniform(0.8, 1.6), rng.uniform(-12.0, 12.0)
    h, w = int(s * scale * rng.uniform(1.1, 1.4)), int(s * scale * rng.uniform(1.0, 1.3))
    a = np.radians(rot)
    r = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    centre = np.array([w / 2 + rng.uniform(-0.05, 0.05) * w, h / 2 + rng.uniform(-0.05, 0.05) * h])
    t = centre - r @ np.array([s / 2, s / 2])
    m = np.column_stack([r, t])  # frame pixel (edge origin) -> photo pixel
    shift = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1.0]])
    mc = (np.linalg.inv(shift) @ np.vstack([m, [0, 0, 1]]) @ shift)[:2]
    photo = cv2.warpAffine(pic, mc, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    inside = cv2.warpAffine(np.ones((s, s), np.float32), mc, (w, h), flags=cv2.INTER_LINEAR)
    photo = photo * inside[..., None] + clutter(rng, h, w) * (1 - inside[..., None])

    # photographic variation
    photo = photo * rng.uniform(0.8, 1.2, 3) * rng.uniform(0.8, 1.15)
    photo = np.clip(photo, 0, 1) ** rng.uniform(0.8, 1.25)
    sigma = rng.uniform(0.0, 1.2)
    if sigma > 0.2:
        photo = cv2.GaussianBlur(photo.astype(np.float32), (0, 0), sigma)
    photo = photo * 255 + rng.normal(0, rng.uniform(2, 8), photo.shape)
    photo = np.clip(np.round(photo), 0, 255).astype(np.uint8)

    truth = hair_maps(strands, size=128, occluder_z=bust.front_z(View(), 128))
    return {
        "photo": photo,
        "frame_to_photo": m,
        "mask": np.asarray(truth.mask),
        "orientation": np.asarray(truth.orientation),
        "strands": strands,
        "family": family,
        "seed": int(seed),
    }
