"""One hairstyle in several views -> the network samples (paper §3.3).

Dataset v1 (the paper's settings): yaw uniform in +-30 degrees, pitch and roll
+-15, one traced sketch per view. Dataset v2: yaw over the whole circle,
weighted toward the front (:data:`YAW_BUCKETS`), and each view's ``sketch`` is
traced or hand-drawn-like (``core/handdrawn.py``), its kind in the record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hairsketch.core.frame import Box, View
from hairsketch.core.handdrawn import hand_sketch
from hairsketch.core.raster import hair_maps, voxelize
from hairsketch.core.sketch import draw_strokes
from hairsketch.core.strands import Strands
from hairsketch.core.trace import TraceConfig, random_selection_strokes, trace_sketch

__all__ = [
    "SampleConfig",
    "random_views",
    "make_samples",
    "ARRAY_KEYS",
    "V2_KEYS",
    "YAW_BUCKETS",
    "yaw_bucket",
]

#: The yaw buckets of the v2 view sampler: ``|yaw|`` in [0, 45) front, [45, 135) side, [135, 180] back.
YAW_BUCKETS = (("front", 0.0, 45.0), ("side", 45.0, 135.0), ("back", 135.0, 180.0))

#: Arrays stored per sample, with their on-disk dtype.
ARRAY_KEYS = {
    "orientation": np.float16,  # (2, 128, 128) dense 2D orientation map
    "mask": np.bool_,  # (128, 128) visible hair
    "depth": np.float16,  # (128, 128) bust depth map
    "sketch": np.float16,  # (2, 128, 128) traced sketch map
    "sketch_random": np.float16,  # (2, 128, 128) random-selection sketch map (ablation)
    "field": np.float16,  # (3, D, H, W) 3D orientation field in the view
}
#: Arrays only v2 samples have (``sketch`` is then the record's ``sketch_kind``).
V2_KEYS = {
    "sketch_mask": np.bool_,  # (128, 128) the sketch's own mask: the lasso's loops, or the true mask
    "sketch_traced": np.float16,  # (2, 128, 128) the traced sketch of the view, whatever the kind
}


@dataclass(frozen=True)
class SampleConfig:
    """How views and sketches are drawn for each style."""

    views: int = 4
    """Views per style; view 0 is the front view, the rest random."""
    yaw: float = 180.0
    """Random yaw range, +- degrees (paper §3.3: 30)."""
    pitch: float = 15.0
    """Random pitch range, +- degrees."""
    roll: float = 15.0
    """Random roll range, +- degrees."""
    strokes: tuple[int, int] = (8, 40)
    """Range of the number of sketch strokes per sample (inclusive)."""
    size: int = 128
    """Image side."""
    yaw_weights: tuple[float, float, float] | None = (0.5, 0.35, 0.15)
    """Shares of the front, side and back :data:`YAW_BUCKETS` among the random views
    (clipped to ``yaw``); None: yaw uniform in +-``yaw`` (dataset v1)."""
    hand_share: float = 0.65
    """Share of views whose sketch is hand-drawn-like (``hand`` or ``partial``); 0: all traced
    and no v2 arrays (dataset v1)."""

    @classmethod
    def v1(cls, **kw) -> SampleConfig:
        """The settings of dataset v1 (the paper's views, traced sketches only)."""
        return cls(**{"yaw": 30.0, "yaw_weights": None, "hand_share": 0.0, **kw})

    @property
    def is_v1(self) -> bool:
        return self.yaw_weights is None and self.hand_share == 0.0


def yaw_bucket(yaw: float) -> str:
    """``"front"``, ``"side"`` or ``"back"`` for a yaw in degrees (any turn)."""
    a = abs((float(yaw) + 180.0) % 360.0 - 180.0)
    return "front" if a < 45.0 else "side" if a < 135.0 else "back"


def random_views(rng: np.random.Generator, config: SampleConfig) -> list[View]:
    """View 0 is the front; the others are random in the configured ranges.

    v1 (``yaw_weights`` None): yaw uniform in +-``yaw``. v2: a bucket of
    :data:`YAW_BUCKETS` drawn by ``yaw_weights`` (buckets beyond ``yaw`` left
    out), ``|yaw|`` uniform in it, either sign; pitch and roll uniform in +-range.
    """
    views = [View()]
    for _ in range(config.views - 1):
        if config.yaw_weights is None:
            y, p, r = rng.uniform(-1, 1, 3) * [config.yaw, config.pitch, config.roll]
        else:
            y = _weighted_yaw(rng, config.yaw_weights, config.yaw)
            p, r = rng.uniform(-1, 1, 2) * [config.pitch, config.roll]
        views.append(View(round(float(y), 3), round(float(p), 3), round(float(r), 3)))
    return views[: config.views]


def _weighted_yaw(rng: np.random.Generator, weights, limit: float) -> float:
    lo = np.array([b[1] for b in YAW_BUCKETS])
    hi = np.minimum([b[2] for b in YAW_BUCKETS], limit)
    w = np.where(hi > lo, np.asarray(weights, np.float64), 0.0)
    if w.sum() <= 0:
        raise ValueError(f"no yaw bucket has weight within +-{limit} degrees")
    k = int(rng.choice(3, p=w / w.sum()))
    a, sign = rng.uniform(lo[k], hi[k]), rng.choice([-1.0, 1.0])
    return float(sign * a)


def make_samples(
    strands: Strands, bust, views: list[View], box: Box, rng: np.random.Generator, config: SampleConfig
) -> tuple[dict[str, np.ndarray], list[dict]]:
    """Every array of every view, stacked on a leading sample axis, and per-view metadata."""
    keys = dict(ARRAY_KEYS) if config.is_v1 else {**ARRAY_KEYS, **V2_KEYS}
    out: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    meta = []
    size = config.size
    for view in views:
        rotated = strands.rotated(view)
        maps = hair_maps(rotated, size=size, occluder_z=bust.front_z(view, size))
        n = int(rng.integers(config.strokes[0], config.strokes[1] + 1))
        strokes = trace_sketch(maps.orientation, maps.mask, rng, TraceConfig(n_strokes=n))
        rand = random_selection_strokes(rotated, n, rng, size=size)
        traced = draw_strokes(strokes, (size, size))
        out["orientation"].append(maps.orientation)
        out["mask"].append(maps.mask)
        out["depth"].append(bust.depth_map(view, size))
        out["sketch_random"].append(draw_strokes(rand, (size, size)))
        out["field"].append(voxelize(rotated, box))
        rec = {"view": view.to_dict(), "strokes": len(strokes), "mask_pixels": int(maps.mask.sum())}
        if config.is_v1:
            out["sketch"].append(traced)
        else:
            rec["yaw_bucket"] = yaw_bucket(view.yaw)
            out["sketch_traced"].append(traced)
            if rng.random() < config.hand_share:
                h = hand_sketch(maps.orientation, maps.mask, rng)
                out["sketch"].append(draw_strokes(h.strokes, (size, size)))
                out["sketch_mask"].append(h.mask)
                rec.update(
                    sketch_kind=h.kind,
                    strokes=len(h.strokes),
                    coverage=round(h.coverage, 3),
                    off_mask_strokes=len(h.off_mask),
                    outline_strokes=len(h.outline),
                    lasso_points=[len(p) for p in h.lasso],
                )
            else:
                out["sketch"].append(traced)
                out["sketch_mask"].append(maps.mask)
                rec.update(sketch_kind="traced", coverage=1.0)
        meta.append(rec)
    arrays = {k: np.stack(v).astype(keys[k]) for k, v in out.items()}
    return arrays, meta
