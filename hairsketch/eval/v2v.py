"""``hairsketch eval v2v``: V2VNet against its baselines on held-out pairs (paper section 4).

Every method sees the same test pairs (``data build-v2v``'s ``test`` split,
styles never trained on): R(Y), the rotated and cropped field grown from
O2VNet's front-view prediction, and the new view's true orientation map
and bust depth. Methods:

* ``no update``: keep R(Y);
* ``from scratch``: O2VNet on the new view's maps alone;
* each update network given (V2VNet, the Delanoy-style 2D update).

Every output is scored as the product uses it (cells above the model's
calibrated occupancy threshold, as unit vectors), per pair, then averaged:

* ``hidden``: the mean angle to R(Y) over R(Y)'s occupied voxels hidden in
  the new view (Gamma, :func:`~hairsketch.models.v2v_losses.invisible_index`);
  a hidden voxel the method emptied counts 90 degrees. Preservation: lower
  is better.
* ``visible``: the angle between the (x, y) of each column's front-most
  occupied voxel and the new view's true orientation map, over the columns
  inside the true mask that have hair (the map subsampled to the field's
  H x W as the networks' training does).
* ``iou``: the new-view silhouette (columns with any occupied voxel) against
  the true mask.
* ``field angle`` / ``field iou``: against the true field Y* of the view
  (:func:`~hairsketch.core.metrics.field_metrics`).
"""

from __future__ import annotations

import os

import numpy as np
import torch

from hairsketch.core.metrics import angle_deg, field_metrics, front_layer, mask_iou
from hairsketch.models.inference import orientation_to_field, update_field
from hairsketch.progress import Progress
from hairsketch.training.data import load_split
from hairsketch.training.tasks import _fit

__all__ = ["FIGURES", "evaluate_v2v", "format_v2v_table", "score_update"]

#: Column keys, in table order, with their headings.
FIGURES = {
    "hidden": "hidden°",
    "visible": "visible°",
    "iou": "mask IoU",
    "field_angle": "field°",
    "field_iou": "field IoU",
}


def _hidden(rotated: np.ndarray) -> np.ndarray:
    from hairsketch.models.v2v_losses import invisible_index

    return invisible_index(torch.from_numpy(np.ascontiguousarray(rotated))[None]).numpy()[0]


def score_update(
    pred: np.ndarray, rotated: np.ndarray, true_field: np.ndarray, orientation: np.ndarray, mask: np.ndarray
) -> dict[str, float]:
    """The figures of one pair (module docstring).

    pred, rotated, true_field : (3, D, H, W); orientation : (2, S, S) and
    mask : (S, S), the new view's true maps, S a multiple of H.
    """
    h, w = pred.shape[2:]
    hidden = _hidden(rotated)
    ang = angle_deg(pred, rotated, 0)
    cols, xy = front_layer(pred)
    true_mask = _fit(np.asarray(mask, bool), (h, w))
    true_ori = _fit(np.asarray(orientation, np.float32), (h, w))
    seen = cols & true_mask
    fm = field_metrics(pred[None], true_field[None])
    return {
        "hidden": float(ang[hidden].mean()) if hidden.any() else float("nan"),
        "visible": float(angle_deg(xy, true_ori, 0)[seen].mean()) if seen.any() else 90.0,
        "iou": mask_iou(cols, true_mask),
        "field_angle": fm["angle"],
        "field_iou": fm["iou"],
    }


def evaluate_v2v(
    data: str | os.PathLike,
    updates: dict[str, torch.nn.Module],
    o2v: torch.nn.Module | None = None,
    limit: int | None = None,
    quiet: bool = False,
    split: str = "test",
) -> dict[str, dict]:
    """{method: figures} for "no update", "from scratch" (when ``o2v`` is given) and each
    of ``updates`` (V2VNet-style models: ``forward(field, maps)``), plus ``"_samples"``."""
    keys = ("rotated", "orientation", "depth", "mask", "field")
    test = load_split(data, split, keys, limit)
    n = len(test["style"])
    names = ["no update", *(["from scratch"] if o2v is not None else []), *updates]
    rows: dict[str, list] = {k: [] for k in names}
    ref = next(iter(updates.values()), o2v)
    grid = (ref.config.depth, ref.config.volume_size, ref.config.volume_size) if ref else None
    size = (ref.config.image_size,) * 2 if ref else None
    with Progress(n, "pairs", "eval V2VNet", every=1.0, enabled=not quiet) as bar:
        for i in range(n):
            a = {k: test[k][i].astype(np.float32) if k != "mask" else test[k][i] for k in keys}
            if ref is not None:  # data larger than the networks (tiny test presets) is subsampled
                a = {k: _fit(v, grid if v.ndim == 4 else size) for k, v in a.items()}
            preds = {"no update": a["rotated"]}
            if o2v is not None:
                preds["from scratch"] = orientation_to_field(o2v, a["orientation"], a["depth"])
            for k, model in updates.items():
                preds[k] = update_field(model, a["rotated"], a["orientation"], a["depth"])
            for k, p in preds.items():
                rows[k].append(score_update(p, a["rotated"], a["field"], a["orientation"], a["mask"]))
            bar.update(1)
    out = {k: {f: float(np.nanmean([r[f] for r in v])) for f in FIGURES} for k, v in rows.items()}
    out["_samples"] = {"pairs": n, "styles": len(set(test["style"].tolist()))}
    return out


def format_v2v_table(ev: dict, times: dict[str, float] | None = None) -> str:
    """The eval table as Markdown (angles in degrees; lower is better except IoU)."""
    times = times or {}
    head = "| method | " + " | ".join(FIGURES.values()) + " | time |"
    lines = [head, "|---" * (len(FIGURES) + 2) + "|"]
    for name, figs in ev.items():
        if name.startswith("_"):
            continue
        cells = [f"{figs[k]:.3f}" if k.endswith("iou") else f"{figs[k]:.2f}" for k in FIGURES]
        t = f"{times[name]:.3f} s" if name in times else ""
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {t} |")
    s = ev.get("_samples")
    if s:
        lines.append(f"\n{s['pairs']} held-out pairs of {s['styles']} styles.")
    return "\n".join(lines)
