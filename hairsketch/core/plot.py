"""Line plots drawn with Pillow (loss curves): no plotting library needed."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["line_plot", "PALETTE"]

PALETTE = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14), (23, 190, 207)]


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    if not hi > lo:
        return [lo]
    step = 10 ** math.floor(math.log10((hi - lo) / n))
    for m in (1, 2, 5, 10):
        if (hi - lo) / (step * m) <= n:
            step *= m
            break
    first = math.ceil(lo / step) * step
    return [first + i * step for i in range(int((hi - first) / step) + 1)]


def line_plot(
    panels: Sequence[tuple[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]]],
    path: str | os.PathLike | None = None,
    size: tuple[int, int] = (420, 260),
    logy: bool = False,
) -> np.ndarray:
    """Panels side by side, each ``(title, {label: (x, y)})``; returns (H, W, 3) uint8 and
    writes a PNG when ``path`` is given. Non-finite values are skipped."""
    from PIL import Image, ImageDraw

    w, h = size
    img = Image.new("RGB", (w * len(panels), h), "white")
    draw = ImageDraw.Draw(img)
    left, right, top, bottom = 52, 10, 22, 26
    for p, (title, series) in enumerate(panels):
        x0 = p * w
        pts = {k: (np.asarray(x, float), np.asarray(y, float)) for k, (x, y) in series.items()}
        if logy:
            pts = {
                k: (x, np.where(y > 0, np.log10(np.where(y > 0, y, 1)), np.nan)) for k, (x, y) in pts.items()
            }
        xs = np.concatenate([x for x, y in pts.values()] + [np.zeros(0)])
        ys = np.concatenate([y for x, y in pts.values()] + [np.zeros(0)])
        ok = np.isfinite(ys)
        draw.text((x0 + left, 4), title, fill="black")
        if not ok.any():
            continue
        xlo, xhi = float(xs.min()), float(xs.max()) or 1.0
        ylo, yhi = float(np.percentile(ys[ok], 1)), float(np.percentile(ys[ok], 99))
        if yhi <= ylo:
            ylo, yhi = ylo - 1, yhi + 1
        pad = 0.05 * (yhi - ylo)
        ylo, yhi = ylo - pad, yhi + pad

        def to_px(x, y, x0=x0, xlo=xlo, xhi=xhi, ylo=ylo, yhi=yhi):
            u = x0 + left + (x - xlo) / max(xhi - xlo, 1e-12) * (w - left - right)
            v = top + (yhi - np.clip(y, ylo, yhi)) / (yhi - ylo) * (h - top - bottom)
            return u, v

        draw.rectangle([x0 + left, top, x0 + w - right, h - bottom], outline=(160, 160, 160))
        for t in _ticks(ylo, yhi):
            _, v = to_px(xlo, t)
            draw.line([x0 + left - 3, v, x0 + left, v], fill="black")
            label = f"1e{t:g}" if logy else f"{t:.3g}"
            draw.text((x0 + 2, v - 6), label, fill="black")
        for t in _ticks(xlo, xhi):
            u, _ = to_px(t, ylo)
            draw.line([u, h - bottom, u, h - bottom + 3], fill="black")
            draw.text((u - 10, h - bottom + 5), f"{t:g}", fill="black")
        for i, (label, (x, y)) in enumerate(pts.items()):
            color = PALETTE[i % len(PALETTE)]
            good = np.isfinite(y)
            u, v = to_px(x[good], y[good])
            if len(u) > 1:
                draw.line(list(zip(u.tolist(), v.tolist(), strict=True)), fill=color, width=2)
            elif len(u) == 1:
                draw.ellipse([u[0] - 2, v[0] - 2, u[0] + 2, v[0] + 2], fill=color)
            draw.text((x0 + w - right - 150, top + 4 + 12 * i), label, fill=color)
    arr = np.asarray(img)
    if path is not None:
        from hairsketch.core.images import save_png

        save_png(path, arr)
    return arr
