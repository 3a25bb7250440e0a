"""Colour and texture the hair: a colour or a root-to-tip gradient, or an image on the scalp.

Colours are linear RGB in [0, 1], as ``Strands.colors``; they go into the
strands, so every export carries them (see ``strands.py`` for the per-vertex
rule).

``color_strands(strands, root_rgb)`` gives the selected strands (or all) one
colour; with ``tip_rgb`` it is a gradient along each strand, linear in the
arclength from the root (``root_rgb`` at the root, ``tip_rgb`` at the tip) and
mixed in sRGB-encoded values, so that it looks even (mixed in linear RGB, dark
roots to blond tips look blond from a third of the way down).
A gradient makes the colours per vertex (the unselected strands keep theirs,
repeated along them); a plain colour keeps per-strand colours per strand.

``texture_strands(strands, image)`` colours each selected strand with the image
pixel at its root's scalp UV, :func:`hairsketch.strands.formats.alembic.groom_root_uv`,
the same ``groom_root_uv`` the Alembic export writes: ``u`` runs along the
image's columns (left to right), ``v`` along its rows (top to bottom, as
Unreal reads a texture), bilinear between pixel centres, clamped at the
edges. The top of the head is the image centre.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.strands.formats.alembic import groom_root_uv
from hairsketch.strands.formats.common import linear_to_srgb, srgb_to_linear
from hairsketch.tools.checks import check_hair, check_rgb, check_selection
from hairsketch.tools.errors import ToolError

__all__ = ["color_strands", "texture_strands", "sample_image", "groom_root_uv", "srgb_encode", "srgb_decode"]


def color_strands(strands: Strands, root_rgb, tip_rgb=None, selection=None) -> Strands:
    """The hair with the selected strands (None: all) coloured ``root_rgb``, or a gradient to ``tip_rgb``.

    root_rgb, tip_rgb : (3,) linear RGB in [0, 1]; selection : (S,) bool or None
    """
    tool = "color"
    strands = check_hair(strands, tool)
    root = check_rgb(root_rgb, tool, "root colour" if tip_rgb is not None else "colour")
    tip = None if tip_rgb is None else check_rgb(tip_rgb, tool, "tip colour")
    sel = check_selection(selection, len(strands), tool)
    if tip is None and not strands.per_vertex_colors:
        colors = np.array(strands.colors)
        colors[sel] = root
        return strands.with_colors(colors)
    colors = np.array(strands.vertex_colors)
    rows = sel[strands.strand_index]
    if tip is None:
        colors[rows] = root
    else:
        f = strands.arclength / np.maximum(strands.lengths, 1e-12)[strands.strand_index]
        f = np.clip(f[rows], 0.0, 1.0)[:, None]
        colors[rows] = srgb_decode(srgb_encode(root) * (1.0 - f) + srgb_encode(tip) * f)
    return strands.with_colors(colors)


def srgb_encode(linear) -> np.ndarray:
    """Linear RGB in [0, 1] to sRGB-encoded values in [0, 1], float64 (the formats' curve)."""
    return linear_to_srgb(linear, np.float64)


def srgb_decode(encoded) -> np.ndarray:
    """Inverse of :func:`srgb_encode` (values clipped to [0, 1] first)."""
    return srgb_to_linear(np.clip(np.asarray(encoded, np.float64), 0.0, 1.0))


def sample_image(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples (K, 3) float64 of an (H, W, 3) image at uv (K, 2) in [0, 1] (u: columns, v: rows)."""
    h, w = image.shape[:2]
    x = np.clip(np.asarray(uv[:, 0], np.float64) * w - 0.5, 0.0, w - 1.0)
    y = np.clip(np.asarray(uv[:, 1], np.float64) * h - 0.5, 0.0, h - 1.0)
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    img = image.astype(np.float64)
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bottom = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def check_image(image, tool: str = "texture") -> np.ndarray:
    """(H, W, 3) float64 in [0, 1]; uint8 images are divided by 255, an alpha channel is dropped."""
    try:
        a = np.asarray(image)
    except (TypeError, ValueError):
        raise ToolError(f"{tool}: the image must be an (H, W, 3) array of colours") from None
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.shape[0] < 1 or a.shape[1] < 1:
        raise ToolError(f"{tool}: the image must be an (H, W, 3) array of colours, got shape {a.shape}")
    if a.dtype == np.uint8:
        a = a / 255.0
    elif not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
        raise ToolError(f"{tool}: the image must hold numbers, got {a.dtype}")
    a = a[..., :3].astype(np.float64)
    if not np.isfinite(a).all() or a.min() < 0.0 or a.max() > 1.0:
        raise ToolError(f"{tool}: the image's colours are out of range: each channel must be in [0, 1]")
    return a


def texture_strands(strands: Strands, image, selection=None) -> Strands:
    """The hair with each selected strand (None: all) coloured by ``image`` at its root's ``groom_root_uv``.

    image : (H, W, 3) float linear RGB in [0, 1] (or uint8); selection : (S,) bool or None
    """
    tool = "texture"
    strands = check_hair(strands, tool)
    img = check_image(image, tool)
    sel = check_selection(selection, len(strands), tool)
    rgb = sample_image(img, groom_root_uv(strands.roots[sel])).astype(np.float32)
    if not strands.per_vertex_colors:
        colors = np.array(strands.colors)
        colors[sel] = rgb
        return strands.with_colors(colors)
    colors = np.array(strands.colors)
    rows = sel[strands.strand_index]
    colors[rows] = np.repeat(rgb, strands.counts[sel], axis=0)
    return strands.with_colors(colors)
