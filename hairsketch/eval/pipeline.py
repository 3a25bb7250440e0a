"""``hairsketch eval pipeline``: sketch -> S2ONet -> O2VNet -> grown strands, against the true hair.

For each held-out style (the dataset's ``test`` split, front view), the
stored traced sketch and mask go through :func:`build_from_maps`; the true
strands are regenerated from the style's seed. Both are drawn with the
z-buffered rasterizer (bust as occluder) in the input view, from the side
(yaw 90) and from the back (yaw 180), and compared:

* angle: mean angle (degrees) between the grown and the true 2D orientation
  over the pixels where both have hair;
* IoU: the two hair masks.

The field error is :func:`~hairsketch.core.metrics.field_metrics` of the
predicted field against the stored true field. Stage times are per style.
"""

from __future__ import annotations

import os
import time

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.metrics import angle_deg, field_metrics, mask_iou
from hairsketch.core.raster import hair_maps
from hairsketch.dataset.reader import Dataset
from hairsketch.models.contour import ContourConfig
from hairsketch.pipeline import build_from_maps
from hairsketch.progress import Progress
from hairsketch.strands.styles import generate_style

__all__ = [
    "VIEWS",
    "compare_maps",
    "evaluate_pipeline",
    "format_pipeline_table",
    "score_views",
    "views_and_field_lines",
]

VIEWS = {
    "input (front)": View(),
    "side (yaw 90)": View(90.0, 0.0, 0.0),
    "back (yaw 180)": View(180.0, 0.0, 0.0),
}


def compare_maps(pred, true) -> dict[str, float]:
    """Angle over the pixels both masks share, and the masks' IoU (HairMaps in, floats out)."""
    both = pred.mask & true.mask
    angle = angle_deg(pred.orientation, true.orientation, 0)[both].mean() if both.any() else 90.0
    return {"angle": float(angle), "iou": mask_iou(pred.mask, true.mask)}


def score_views(grown, true, bust) -> dict[str, float]:
    """``{"VIEW|angle": ..., "VIEW|iou": ...}`` of grown against true strands in each of VIEWS."""
    row = {}
    for name, view in VIEWS.items():
        occ = bust.front_z(view, 128)
        got = hair_maps(grown.rotated(view), size=128, occluder_z=occ)
        want = hair_maps(true.rotated(view), size=128, occluder_z=occ)
        for k, v in compare_maps(got, want).items():
            row[f"{name}|{k}"] = v
    return row


def views_and_field_lines(m: dict) -> list[str]:
    """The per-view table and the field line of a mean row (``score_views`` and ``field_*`` keys)."""
    lines = [f"{'view':<18}{'angle':>9}{'IoU':>8}"]
    for name in VIEWS:
        lines.append(f"{name:<18}{m[name + '|angle']:>8.2f}°{m[name + '|iou']:>8.3f}")
    return lines + [
        "",
        f"field: MSE {m['field_mse']:.4f}, angle {m['field_angle']:.2f}° over true cells, "
        f"occupancy IoU {m['field_iou']:.3f}",
    ]


def evaluate_pipeline(
    data: str | os.PathLike,
    styles: int = 20,
    s2o: str = "s2o",
    o2v: str = "o2v",
    quiet: bool = False,
    contour: ContourConfig | None = ContourConfig(),
    split: str = "test",
) -> dict:
    """Per-view figures, field figures and stage times, averaged over ``styles`` styles of
    ``split`` (``contour=None``: the networks' field alone, without the contour constraint)."""
    ds = Dataset(data, split)
    fronts = [i for i, r in enumerate(ds.records) if r["view_index"] == 0][:styles]
    if not fronts:
        raise ValueError(f"{data}: no {split} styles")
    bust = Bust.default()
    cfg = ds.manifest["config"]
    rows: list[dict] = []
    with Progress(len(fronts), "styles", "eval pipeline", every=1.0, enabled=not quiet) as bar:
        for i in fronts:
            s = ds[i]
            rec = s["record"]
            built = build_from_maps(s["sketch"], s["mask"], View(), bust, s2o, o2v, contour=contour)
            t0 = time.perf_counter()
            true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
            row = {f"t_{k}": v for k, v in built.timings.items()}
            row.update(
                {f"field_{k}": v for k, v in field_metrics(built.field[None], s["field"][None]).items()}
            )
            row.update(score_views(built.strands, true, bust))
            row["t_compare"] = time.perf_counter() - t0
            row["strands"] = len(built.strands)
            rows.append(row)
            bar.update(1, note=f"{rec['family']}: IoU {row['input (front)|iou']:.2f}")
    mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    return {"styles": len(rows), "mean": mean, "rows": rows, "contour": contour is not None}


def format_pipeline_table(ev: dict) -> str:
    m = ev["mean"]
    lines = [
        f"pipeline{'' if ev.get('contour', True) else ', network field alone (no contour)'}: "
        f"{ev['styles']} held-out styles, front-view traced sketch -> strands "
        f"({m['strands']:.0f} strands on average)",
        *views_and_field_lines(m),
        "stage times (s): "
        + ", ".join(
            f"{k[2:]} {m[k]:.3f}" for k in ("t_load", "t_s2o", "t_o2v", "t_contour", "t_growth") if k in m
        ),
    ]
    return "\n".join(lines)
