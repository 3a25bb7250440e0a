"""One hairstyle in several views -> the network samples (paper §3.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hairsketch.core.frame import Box, View
from hairsketch.core.raster import hair_maps, voxelize
from hairsketch.core.sketch import draw_strokes
from hairsketch.core.trace import TraceConfig, random_selection_strokes, trace_sketch
from hairsketch.strands.strands import Strands

__all__ = ["SampleConfig", "random_views", "make_samples", "ARRAY_KEYS"]

#: Arrays stored per sample, with their on-disk dtype.
ARRAY_KEYS = {
    "orientation": np.float16,  # (2, 128, 128) dense 2D orientation map
    "mask": np.bool_,  # (128, 128) visible hair
    "depth": np.float16,  # (128, 128) bust depth map
    "sketch": np.float16,  # (2, 128, 128) traced sketch map
    "sketch_random": np.float16,  # (2, 128, 128) random-selection sketch map (ablation)
    "field": np.float16,  # (3, D, H, W) 3D orientation field in the view
}


@dataclass(frozen=True)
class SampleConfig:
    """How views and sketches are drawn for each style."""

    views: int = 4
    """Views per style; view 0 is the front view, the rest random."""
    yaw: float = 30.0
    """Random yaw range, +- degrees (paper §3.3)."""
    pitch: float = 15.0
    """Random pitch range, +- degrees."""
    roll: float = 15.0
    """Random roll range, +- degrees."""
    strokes: tuple[int, int] = (8, 40)
    """Range of the number of sketch strokes per sample (inclusive)."""
    size: int = 128
    """Image side."""


def random_views(rng: np.random.Generator, config: SampleConfig) -> list[View]:
    """View 0 is the front; the others are uniform in the configured ranges."""
    views = [View()]
    for _ in range(config.views - 1):
        y, p, r = rng.uniform(-1, 1, 3) * [config.yaw, config.pitch, config.roll]
        views.append(View(round(float(y), 3), round(float(p), 3), round(float(r), 3)))
    return views[: config.views]


def make_samples(
    strands: Strands, bust, views: list[View], box: Box, rng: np.random.Generator, config: SampleConfig
) -> tuple[dict[str, np.ndarray], list[dict]]:
    """Every array of every view, stacked on a leading sample axis, and per-view metadata."""
    out: dict[str, list[np.ndarray]] = {k: [] for k in ARRAY_KEYS}
    meta = []
    size = config.size
    for view in views:
        rotated = strands.rotated(view)
        maps = hair_maps(rotated, size=size, occluder_z=bust.front_z(view, size))
        n = int(rng.integers(config.strokes[0], config.strokes[1] + 1))
        strokes = trace_sketch(maps.orientation, maps.mask, rng, TraceConfig(n_strokes=n))
        rand = random_selection_strokes(rotated, n, rng, size=size)
        out["orientation"].append(maps.orientation)
        out["mask"].append(maps.mask)
        out["depth"].append(bust.depth_map(view, size))
        out["sketch"].append(draw_strokes(strokes, (size, size)))
        out["sketch_random"].append(draw_strokes(rand, (size, size)))
        out["field"].append(voxelize(rotated, box))
        meta.append({"view": view.to_dict(), "strokes": len(strokes), "mask_pixels": int(maps.mask.sum())})
    arrays = {k: np.stack(v).astype(ARRAY_KEYS[k]) for k, v in out.items()}
    return arrays, meta
