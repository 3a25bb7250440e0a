"""``hairsketch eval models``: S2ONet and O2VNet against the paper's baselines, on held-out styles.

Every method sees the same test samples (the dataset's ``test`` split,
styles never trained on). S2ONet methods get the traced sketch and the true
mask, as a user's sketch would give them; O2VNet methods get the true
orientation map and the bust depth, and are scored on the field the
product uses (:func:`~hairsketch.models.inference.orientation_to_field`:
cells above the model's calibrated occupancy threshold, as unit vectors).
S2ONet methods are scored on their raw output. Figures are from
:mod:`hairsketch.core.metrics`, averaged per sample.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np
import torch

from hairsketch.core.metrics import angle_deg, field_metrics, mask_iou
from hairsketch.models.inference import orientation_to_field, s2o_input
from hairsketch.models.laplace import diffuse_strokes
from hairsketch.progress import Progress
from hairsketch.training.data import load_split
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
    """{method: figures} for Laplacian diffusion, copying the strokes, and each model.

    Every method gets the sample's sketch (its kind: traced, hand-drawn-like or partial)
    and the mask it was drawn with (``sketch_mask``; a v1 sample's true mask) and is scored
    on the pixels of both masks. Figures: ``mse`` pools every such pixel of the split;
    ``mse_per_sample`` is the mean of per-sample MSEs (small masks weigh as much as large
    ones); ``angle`` is per pixel; ``stroke_mse`` pools the stroke pixels only (where
    copying the stroke is the baseline); ``by_kind`` is ``mse`` per sketch kind.
    ``"_samples"`` counts samples, styles and samples per kind.
    """
    test = load_split(data, split, ("sketch", "sketch_mask", "mask", "orientation"), limit)
    n = len(test["style"])
    names = ["Laplacian diffusion", "copy the strokes", *models]
    kinds = sorted(set(test["sketch_kind"].tolist()))
    sums = {k: {"sq": 0.0, "ang": 0.0, "stroke": 0.0, **{f"sq_{c}": 0.0 for c in kinds}} for k in names}
    per = {k: [] for k in names}
    count = {"px": 0, "stroke": 0, **{f"px_{c}": 0 for c in kinds}}
    with Progress(n, "samples", "eval S2ONet", every=1.0, enabled=not quiet) as bar:
        for i in range(n):
            sketch = test["sketch"][i].astype(np.float32)
            drawn, kind = test["sketch_mask"][i], test["sketch_kind"][i]
            region = drawn & test["mask"][i]
            if not region.any():
                bar.update(1)
                continue
            true = test["orientation"][i].astype(np.float32) * region
            on = region & (np.abs(sketch).sum(0) > 0)
            diffusion = diffuse_strokes(sketch, drawn)
            preds = {"Laplacian diffusion": diffusion, "copy the strokes": sketch * drawn}
            with torch.inference_mode():
                for k, m in models.items():
                    x = s2o_input(m, sketch, drawn, diffusion)[None]
                    preds[k] = m(torch.from_numpy(x))[0].numpy()
            px = int(region.sum())
            count["px"] += px
            count[f"px_{kind}"] += px
            count["stroke"] += int(on.sum())
            for k, p in preds.items():
                err = ((p - true) ** 2).sum(0)
                sums[k]["sq"] += float(err[region].sum())
                sums[k][f"sq_{kind}"] += float(err[region].sum())
                sums[k]["stroke"] += float(err[on].sum())
                sums[k]["ang"] += float(angle_deg(p, true, 0)[region].sum())
                per[k].append(float(err[region].mean()))
            bar.update(1)
    if not count["px"]:
        raise ValueError(f"{data}: no {split} sample has a drawn mask over its hair")
    out = {
        k: {
            "mse": v["sq"] / count["px"],
            "mse_per_sample": float(np.mean(per[k])),
            "angle": v["ang"] / count["px"],
            "stroke_mse": v["stroke"] / max(count["stroke"], 1),
            "by_kind": {c: v[f"sq_{c}"] / count[f"px_{c}"] for c in kinds if count[f"px_{c}"]},
        }
        for k, v in sums.items()
    }
    kind_counts = {c: int((test["sketch_kind"] == c).sum()) for c in kinds}
    out["_samples"] = {"samples": n, "styles": len(set(test["style"].tolist())), "kinds": kind_counts}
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
    from hairsketch.core.metrics import occupied
    from hairsketch.models.inference import is_update, raw_update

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
            iou[t].append(mask_iou(pred2 >= t, true))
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
    t, table = calibrate_occupancy(load_generator(path, backend="torch"), data)  # torch batches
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
        lap = s2o["Laplacian diffusion"]
        kinds = list(meta.get("kinds") or lap["by_kind"])
        lines += [
            f"S2ONet: {meta['samples']} test samples of {meta['styles']} held-out styles; sketches: "
            + ", ".join(f"{c} {k}" for c, k in (meta.get("kinds") or {}).items()),
            "MSE over the pixels of the drawn and the true mask; /Lap: against Laplacian diffusion; "
            "stroke: MSE at the stroke pixels",
            f"{'method':<34}{'MSE':>8}{'/Lap':>6}{'paper':>6}{'/Lap ps':>8}"
            + "".join(f"{c[:7] + ' /Lap':>13}" for c in kinds)
            + f"{'stroke':>8}{'angle':>8}{'time':>10}",
        ]
        paper_base = PAPER_TABLE3["Laplacian diffusion"]
        for k, v in s2o.items():
            if k.startswith("_"):
                continue
            # the paper's rows: its own names, and its ablation (ii) by what it is
            paper_key = k if k in PAPER_TABLE3 else ("random selection" if "random selection" in k else None)
            paper = f"{PAPER_TABLE3[paper_key] / paper_base:.2f}" if paper_key else ""
            t = f"{times[k] * 1000:.1f} ms" if k in times else ""
            by = "".join(f"{v['by_kind'].get(c, float('nan')) / lap['by_kind'][c]:>13.2f}" for c in kinds)
            lines.append(
                f"{k:<34}{v['mse']:>8.4f}{v['mse'] / lap['mse']:>6.2f}{paper:>6}"
                f"{v['mse_per_sample'] / lap['mse_per_sample']:>8.2f}{by}{v['stroke_mse']:>8.4f}"
                f"{v['angle']:>7.2f}°{t:>10}"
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
