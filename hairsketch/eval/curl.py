"""Does O2VNet's full objective curl more? The paper's ablation claim, measured on grown strands.

The paper (section 5, O2VNet ablation) reports that without the projection
and Laplacian losses the field's MSE is *comparable*, and that with them the
results have a "higher curling degree, better matching with the ground
truth". This evaluation checks that claim on this project's networks: for
one view per held-out style, each O2VNet variant gets the sample's *true*
orientation map and mask (the image path, so S2ONet plays no part), the
product's contour constraint and growth make strands, and their mean
curvature (:func:`~hairsketch.eval.all_views.mean_curvature`) is compared
with the true strands'. Reported per family and overall: the ratio grown /
true (1 is the truth's curl; the paper's claim is that the full objective's
ratio is nearer 1 than the ablation's, from below).
"""

from __future__ import annotations

import os

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.dataset.reader import Dataset
from hairsketch.eval.all_views import mean_curvature
from hairsketch.progress import Progress

__all__ = ["evaluate_curl", "format_curl_table"]


def evaluate_curl(
    data: str | os.PathLike,
    variants: dict[str, str],
    styles: int | None = None,
    split: str = "test",
    truth_strands: int = 2000,
    quiet: bool = False,
) -> dict:
    """``variants``: label -> O2VNet weights (name or path). For the first view of each of the
    first ``styles`` styles of ``split``: {"rows": [{"family", "style", "true", LABEL: curvature
    of the grown strands}], "labels": [...]}; the truth is regrown with ``truth_strands`` strands
    (the statistic samples at most 2,000 strands either way)."""
    from hairsketch.pipeline import build_from_orientation
    from hairsketch.strands.styles import generate_style

    ds = Dataset(data, split)
    firsts = [i for i, r in enumerate(ds.records) if r["view_index"] == 0][:styles]
    if not firsts:
        raise ValueError(f"{data}: no {split} samples")
    bust = Bust.default()
    n_vertices = ds.manifest["config"]["n_vertices"]
    rows = []
    with Progress(len(firsts), "styles", "eval curl", every=1.0, enabled=not quiet) as bar:
        for i in firsts:
            s = ds[i]
            rec = s["record"]
            view = View(**{k: float(rec["view"][k]) for k in ("yaw", "pitch", "roll")})
            true, _ = generate_style(rec["family"], rec["seed"], truth_strands, n_vertices, bust)
            row = {"family": rec["family"], "style": rec["style"], "true": mean_curvature(true)}
            for label, weights in variants.items():
                built = build_from_orientation(s["orientation"], s["mask"], view, bust, weights)
                row[label] = mean_curvature(built.strands)
            rows.append(row)
            bar.update(1)
    return {"rows": rows, "labels": list(variants), "split": split, "data": str(data)}


def format_curl_table(ev: dict) -> str:
    """Per family and overall: the true curvature (radians per unit of length, the canonical
    frame's) and each variant's ratio of means; then the median of the per-style ratios."""
    labels = ev["labels"]
    rows = ev["rows"]
    families = sorted({r["family"] for r in rows})
    head = (
        "| family | n | true curvature (rad / unit) | " + " | ".join(f"{lb} / true" for lb in labels) + " |"
    )
    lines = [head, "|" + "---|" * (3 + len(labels))]

    def line(name: str, sel: list[dict]) -> str:
        t = float(np.mean([r["true"] for r in sel]))
        ratios = [float(np.mean([r[lb] for r in sel])) / t if t > 0 else float("nan") for lb in labels]
        return f"| {name} | {len(sel)} | {t:.4f} | " + " | ".join(f"{x:.2f}" for x in ratios) + " |"

    for fam in families:
        lines.append(line(fam, [r for r in rows if r["family"] == fam]))
    lines.append(line("**all**", rows))
    med = [float(np.median([r[lb] / r["true"] for r in rows if r["true"] > 0])) for lb in labels]
    lines.append(
        f"| median of the styles' ratios | {len(rows)} | | " + " | ".join(f"{x:.2f}" for x in med) + " |"
    )
    nearer = {
        lb: sum(
            abs(r[lb] / r["true"] - 1) < min(abs(r[o] / r["true"] - 1) for o in labels if o != lb)
            for r in rows
            if r["true"] > 0
        )
        for lb in labels
    }
    lines.append("")
    lines.append(
        "styles whose curl each variant matches best: "
        + ", ".join(f"{lb} {n} of {len(rows)}" for lb, n in nearer.items())
    )
    return "\n".join(lines)
