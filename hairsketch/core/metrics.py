"""Figures of merit for orientation maps and fields (numpy, batch-first).

* Map MSE: over the pixels of the true mask, the squared length of the 2D
  vector error ``|pred - true|^2``, averaged.
* Angle: the angle in degrees between predicted and true directed vectors,
  averaged over the same pixels (for fields: over the truly occupied cells);
  a zero prediction counts as 90 degrees.
* Field MSE: ``|pred - true|^2`` averaged over every cell of the volume.
* Occupancy IoU: cells with ``|v|^2 >= 0.5`` in the prediction against the truth.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.field import OCCUPIED

__all__ = ["angle_deg", "map_metrics", "field_metrics", "occupied", "OCCUPIED"]


def occupied(field: np.ndarray) -> np.ndarray:
    """(..., 3, D, H, W) -> (..., D, H, W) bool."""
    return (np.asarray(field, np.float32) ** 2).sum(axis=-4) >= OCCUPIED


def front_layer(field: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What a field shows its view: field (3, D, H, W) -> (cols (H, W) bool, the pixel
    columns with an occupied cell; xy (2, H, W), the (x, y) of each column's front-most
    occupied cell, largest ``d``, zero-column values where ``cols`` is False)."""
    occ = occupied(field)
    front = np.where(occ, np.arange(field.shape[1])[:, None, None], -1).max(0)
    xy = np.take_along_axis(np.asarray(field)[:2], np.clip(front, 0, None)[None, None], 1)[:, 0]
    return front >= 0, xy


def angle_deg(pred: np.ndarray, true: np.ndarray, axis: int) -> np.ndarray:
    """Angle between vectors along ``axis``, degrees; 90 where either is zero."""
    p = np.asarray(pred, np.float32)
    t = np.asarray(true, np.float32)
    dot = (p * t).sum(axis)
    n = np.sqrt((p * p).sum(axis) * (t * t).sum(axis))
    cos = np.where(n > 1e-12, dot / np.maximum(n, 1e-12), 0.0)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def map_metrics(pred: np.ndarray, true: np.ndarray, mask: np.ndarray) -> dict[str, float]:
    """pred, true : (B, 2, H, W); mask : (B, H, W) -> {"mse", "angle"} over the mask pixels."""
    m = np.asarray(mask, bool)
    if not m.any():
        raise ValueError("map_metrics: the mask is empty")
    err = ((np.asarray(pred, np.float32) - np.asarray(true, np.float32)) ** 2).sum(1)
    return {"mse": float(err[m].mean()), "angle": float(angle_deg(pred, true, 1)[m].mean())}


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two bool masks of one shape; 1.0 when both are empty."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 1.0


def field_metrics(pred: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """pred, true : (B, 3, D, H, W) -> {"mse", "angle", "iou"}."""
    pred = np.asarray(pred, np.float32)
    true = np.asarray(true, np.float32)
    occ_t, occ_p = occupied(true), occupied(pred)
    return {
        "mse": float(((pred - true) ** 2).sum(1).mean()),
        "angle": float(angle_deg(pred, true, 1)[occ_t].mean()) if occ_t.any() else float("nan"),
        "iou": mask_iou(occ_t, occ_p),
    }
