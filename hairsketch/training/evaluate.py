"""``hairsketch eval models``: S2ONet and O2VNet against the paper's baselines, on held-out styles.

Every method sees the same test samples (the dataset's ``test`` split,
styles never trained on). S2ONet methods get the traced sketch and the true
mask, as a user's sketch would give them; O2VNet methods get the true
orientation map and the bust depth, and are scored on the field the
product uses (:func:`~hairsketch.models.inference.orientation_to_field`:
cells above the model's calibrated occupancy threshold, as unit vectors).
S2ONet methods are scored on their raw output. Figures are from
:mod:`hairsketch.training.metrics`, averaged per sample.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np
import torch

from hairsketch.models.inference import orientation_to_field
from hairsketch.models.laplace import diffuse_strokes
from hairsketch.progress import Progress
from hairsketch.training.data import load_split
from hairsketch.training.metrics import field_metrics, map_metrics
from hairsketch.training.tasks import _fit

__all__ = [
    "PAPER_TABLE3",
    "calibrate_occupancy",
    "evaluate_o2v",
    "evaluate_s2o",
    "format_models_table",
    "forward_times",
    "inference_time",
]

#: The paper's Table 3 (MSE of the 2D orientation maps).
PAPER_TABLE3 = {"Laplacian diffusion": 6.98, "random selection": 6.60, "S2ONet": 4.01}

MapMethod = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _mean(rows: list[dict]) -> dict:
    return {k: float(np.nanmean([r[k] for r in rows])) for k in rows[0]}


def _net(model) -> Callable[[np.ndarray], np.ndarray]:
    def run(x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return model(torch.from_numpy(x)).numpy()

    return run


def evaluate_s2o(
    data: str | os.PathLike,
    models: dict[str, torch.nn.Module],
    limit: int | None = None,
    quiet: bool = False,
    split: str = "test",
) -> dict[str, dict]:
    """{method: {"mse", "mse_per_sample", "angle"}} for Laplacian diffusion and each model.

    ``mse`` pools every mask pixel of the test set; ``mse_per_sample`` is the mean of
    the per-sample MSEs (small masks weigh as much as large ones); ``angle`` is per pixel.
    """
    test = load_split(data, split, ("sketch", "mask", "orientation"), limit)
    n = len(test["style"])
    names = ["Laplacian diffusion", *models]
    sq = {k: 0.0 for k in names}
    ang = {k: 0.0 for k in names}
    per = {k: [] for k in names}
    pixels = 0
    runs = {k: _net(m) for k, m in models.items()}
    with Progress(n, "samples", "eval S2ONet", every=1.0, enabled=not quiet) as bar:
        for i in range(n):
            sketch = test["sketch"][i].astype(np.float32)
            mask = test["mask"][i]
            true = test["orientation"][i].astype(np.float32) * mask
            x = np.concatenate([sketch, mask[None].astype(np.float32)])[None]
            preds = {"Laplacian diffusion": diffuse_strokes(sketch, mask)}
            preds.update({k: run(x)[0] for k, run in runs.items()})
            m = int(mask.sum())
            pixels += m
            for k, p in preds.items():
                fig = map_metrics(p[None], true[None], mask[None])
                sq[k] += fig["mse"] * m
                ang[k] += fig["angle"] * m
                per[k].append(fig["mse"])
            bar.update(1)
    out = {
        k: {"mse": sq[k] / pixels, "mse_per_sample": float(np.mean(per[k])), "angle": ang[k] / pixels}
        for k in names
    }
    out["_samples"] = {"samples": n, "styles": len(set(test["style"].tolist()))}
    return out


def evaluate_o2v(
    data: str | os.PathLike,
    models: dict[str, torch.nn.Module],
    limit: int | None = None,
    quiet: bool = False,
    split: str = "test",
) -> dict[str, dict]:
    """{method: {"mse", "angle", "iou"}} for each model in ``models``."""
    test = load_split(data, split, ("orientation", "depth", "field"), limit)
    n = len(test["style"])
    rows: dict[str, list] = {k: [] for k in models}
    with Progress(n, "samples", "eval O2VNet", every=1.0, enabled=not quiet) as bar:
        for i in range(n):
            true = test["field"][i].astype(np.float32)[None]
            ori, depth = test["orientation"][i].astype(np.float32), test["depth"][i].astype(np.float32)
            for k, model in models.items():
                rows[k].append(field_metrics(orientation_to_field(model, ori, depth)[None], true))
            bar.update(1)
    out = {k: _mean(v) for k, v in rows.items()}
    out["_samples"] = {"samples": n, "styles": len(set(test["style"].tolist()))}
    return out


def calibrate_occupancy(
    model: torch.nn.Module, data: str | os.PathLike, limit: int = 48, thresholds=None
) -> tuple[float, dict[float, float]]:
    """The occupancy threshold on ``|v|^2`` that maximizes the mean occupancy IoU on the
    ``val`` split (never the test split); returns it and the IoU per threshold.
    An update network (:func:`~hairsketch.models.inference.is_update`) reads
    the pairs' ``rotated`` R(Y) too."""
    from hairsketch.models.inference import is_update, raw_update
    from hairsketch.training.metrics import occupied

    update = is_update(model)
    keys = ("orientation", "depth", "field", *(("rotated",) if update else ()))
    val = load_split(data, "val", keys, limit)
    grid = thresholds if thresholds is not None else [round(0.05 * k, 2) for k in range(1, 11)]
    run = _net(model)
    iou = {t: [] for t in grid}
    cfg = model.config
    size, grid3 = (cfg.image_size,) * 2, (cfg.depth, cfg.volume_size, cfg.volume_size)
    for i in range(len(val["style"])):
        x = np.concatenate([val["orientation"][i], val["depth"][i][None]]).astype(np.float32)
        x = _fit(x, size)  # data larger than the network (tiny test presets) is subsampled
        raw = raw_update(model, _fit(val["rotated"][i], grid3), x) if update else run(x[None])[0]
        pred2 = (raw**2).sum(0)
        true = occupied(_fit(val["field"][i], grid3))
        for t in grid:
            p = pred2 >= t
            union = (p | true).sum()
            iou[t].append((p & true).sum() / union if union else 1.0)
    mean = {t: float(np.mean(v)) for t, v in iou.items()}
    return max(mean, key=mean.get), mean


def calibrate_weights(path: str | os.PathLike, data: str | os.PathLike) -> float:
    """Calibrate an O2VNet or V2VNet weights file's occupancy threshold on ``data``'s val split and
    store it in its sidecar (``"calibration"``); returns the threshold."""
    import json
    from pathlib import Path

    from hairsketch.fileio import atomic_write
    from hairsketch.models.inference import load_generator, weights_info

    info = weights_info(path)
    t, table = calibrate_occupancy(load_generator(path), data)
    info["calibration"] = {"occupancy": t, "split": "val", "val_iou": {str(k): v for k, v in table.items()}}
    atomic_write(Path(path).with_suffix(".json"), json.dumps(info, indent=1).encode())
    return t


def forward_times(model: torch.nn.Module, runs: int = 7) -> list[float]:
    """Seconds of ``runs`` forward passes at batch 1 on a zero input, after one warm-up."""
    from hairsketch.models.inference import is_update

    cfg = model.config
    if is_update(model):  # R(Y) first, then the maps
        x = (
            torch.zeros(1, 3, cfg.depth, cfg.volume_size, cfg.volume_size),
            torch.zeros(1, cfg.map_channels, cfg.image_size, cfg.image_size),
        )
    else:
        x = (torch.zeros(1, cfg.in_channels, cfg.image_size, cfg.image_size),)
    times = []
    with torch.inference_mode():
        model(*x)
        for _ in range(runs):
            t0 = time.perf_counter()
            model(*x)
            times.append(time.perf_counter() - t0)
    return times


def inference_time(model: torch.nn.Module, runs: int = 7) -> float:
    """Median seconds of one forward pass at batch 1 (:func:`forward_times`)."""
    return float(np.median(forward_times(model, runs)))


def format_models_table(s2o: dict | None, o2v: dict | None, times: dict[str, float]) -> str:
    lines = []
    if s2o:
        meta = s2o["_samples"]
        base = s2o["Laplacian diffusion"]["mse"]
        base_ps = s2o["Laplacian diffusion"]["mse_per_sample"]
        lines += [
            f"S2ONet: {meta['samples']} test samples of {meta['styles']} held-out styles (traced sketches)",
            f"{'method':<34}{'MSE':>9}{'MSE/Lap':>9}{'paper':>7}{'per-sample':>11}{'/Lap':>6}"
            f"{'angle':>9}{'time':>10}",
        ]
        paper_base = PAPER_TABLE3["Laplacian diffusion"]
        for k, v in s2o.items():
            if k.startswith("_"):
                continue
            paper_key = next((p for p in PAPER_TABLE3 if p in k), None) if k != "S2ONet" else "S2ONet"
            paper = f"{PAPER_TABLE3[paper_key] / paper_base:.2f}" if paper_key else ""
            t = f"{times[k] * 1000:.1f} ms" if k in times else ""
            lines.append(
                f"{k:<34}{v['mse']:>9.4f}{v['mse'] / base:>9.2f}{paper:>7}{v['mse_per_sample']:>11.4f}"
                f"{v['mse_per_sample'] / base_ps:>6.2f}{v['angle']:>8.2f}°{t:>10}"
            )
        lines.append("")
    if o2v:
        meta = o2v["_samples"]
        lines += [
            f"O2VNet: {meta['samples']} test samples of {meta['styles']} held-out styles (true maps in)",
            f"{'method':<34}{'MSE':>9}{'angle':>9}{'IoU':>8}{'time':>10}",
        ]
        for k, v in o2v.items():
            if k.startswith("_"):
                continue
            t = f"{times[k]:.3f} s" if k in times else ""
            lines.append(f"{k:<34}{v['mse']:>9.4f}{v['angle']:>8.2f}°{v['iou']:>8.3f}{t:>10}")
    return "\n".join(lines)
