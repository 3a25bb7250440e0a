"""``hairsketch eval portrait``: the portrait path on synthetic portraits with truth.

For each held-out style (:func:`~hairsketch.strands.styles.held_out.held_out_styles`,
seeds beyond the training range) a synthetic portrait (:mod:`.synthetic`) goes
through :func:`~.build.portrait_maps` and the image path
(:func:`~.build.build_from_portrait`). Reported, averaged over the portraits
where a face was found:

* landmarks: the largest distance (photo pixels) between the detected
  landmarks and the bust's landmarks taken into the photo by the true similarity;
* mask IoU of the automatic 128 px mask against the true one;
* orientation error over the pixels both masks share: undirected (the angle
  between the lines, 0..90 degrees) and directed after the sign propagation
  (0..180), and the share of pixels whose sign agrees;
* the pipeline's figures as ``eval pipeline`` reports them for sketches:
  angle and IoU of the grown hair against the true hair in the input view,
  from the side and the back, and the field against the voxelized truth.
"""

from __future__ import annotations

import time

import numpy as np

from hairsketch.tools.portrait import PortraitError

__all__ = ["evaluate_portraits", "format_portrait_table", "map_errors"]


def map_errors(pred_mask, pred_ori, true_mask, true_ori) -> dict[str, float]:
    """Mask IoU and orientation errors (degrees) of 128 px maps (module doc)."""
    both = pred_mask & true_mask
    union = (pred_mask | true_mask).sum()
    dot = (np.asarray(pred_ori) * np.asarray(true_ori)).sum(0)[both]
    dot = np.clip(dot, -1.0, 1.0)
    return {
        "mask_iou": float(both.sum() / union) if union else 1.0,
        "undirected": float(np.degrees(np.arccos(np.abs(dot))).mean()) if both.any() else 90.0,
        "directed": float(np.degrees(np.arccos(dot)).mean()) if both.any() else 180.0,
        "sign_agree": float((dot > 0).mean()) if both.any() else 0.0,
    }


def evaluate_portraits(
    n: int = 20, seed: int = 0, n_strands: int = 10000, roots: int = 10000, log=None
) -> dict:
    """Score the portrait path on ``n`` synthetic portraits (module doc)."""
    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import box_for_grid
    from hairsketch.core.metrics import field_metrics
    from hairsketch.core.raster import voxelize
    from hairsketch.eval.pipeline import score_views
    from hairsketch.strands.growth import GrowthConfig
    from hairsketch.strands.styles.held_out import held_out_styles
    from hairsketch.tools.portrait.align import bust_landmarks_px
    from hairsketch.tools.portrait.build import WORK_SIZE, build_from_portrait, portrait_maps
    from hairsketch.tools.portrait.synthetic import synthetic_portrait

    bust = Bust.default()
    rows, missed = [], []
    for family, style_seed in held_out_styles(n, seed):
        p = synthetic_portrait(family, style_seed, n_strands)
        try:
            t0 = time.perf_counter()
            maps = portrait_maps(p["photo"])
            t_maps = time.perf_counter() - t0
        except PortraitError as e:
            missed.append((family, str(e)))
            if log:
                log(f"{family} {style_seed}: {e}")
            continue
        t = p["frame_to_photo"]
        true_lm = bust_landmarks_px(size=WORK_SIZE) @ t[:, :2].T + t[:, 2]
        row = {"landmarks": float(np.linalg.norm(maps.face.landmarks - true_lm, axis=1).max())}
        row.update(map_errors(maps.mask, maps.orientation, p["mask"], p["orientation"]))
        built = build_from_portrait(maps, bust, growth=GrowthConfig(n_roots=roots))
        true_field = voxelize(p["strands"], box_for_grid(built.field.shape[1:]))
        row.update({f"field_{k}": v for k, v in field_metrics(built.field[None], true_field[None]).items()})
        row.update(score_views(built.strands, p["strands"], bust))
        row["t_maps"] = t_maps
        row.update({f"t_{k}": v for k, v in built.timings.items()})
        rows.append(row)
        if log:
            log(
                f"{family:<18} IoU {row['mask_iou']:.3f}  undirected {row['undirected']:5.1f}°  "
                f"directed {row['directed']:5.1f}°  front IoU {row['input (front)|iou']:.3f}"
            )
    if not rows:
        raise ValueError("no synthetic portrait had a face found")
    mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    return {"portraits": len(rows), "missed": missed, "mean": mean, "rows": rows, "n": n}


def format_portrait_table(ev: dict) -> str:
    from hairsketch.eval.pipeline import views_and_field_lines

    m = ev["mean"]
    lines = [
        f"portrait path: {ev['portraits']} of {ev['n']} synthetic portraits with a face found "
        "(held-out styles, front view)",
        f"landmarks: {m['landmarks']:.1f} px worst of 5 (photo pixels)",
        f"automatic mask IoU: {m['mask_iou']:.3f}",
        f"orientation: undirected {m['undirected']:.1f}°, directed {m['directed']:.1f}° "
        f"(sign agrees on {100 * m['sign_agree']:.1f} % of the shared mask)",
        "",
        *views_and_field_lines(m),
        "stage times (s): "
        + ", ".join(f"{k[2:]} {m[k]:.3f}" for k in ("t_maps", "t_o2v", "t_contour", "t_growth") if k in m),
    ]
    if ev["missed"]:
        lines.append("no face found: " + ", ".join(f for f, _ in ev["missed"]))
    return "\n".join(lines)
