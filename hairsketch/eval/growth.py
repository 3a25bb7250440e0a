"""The growth evaluation: grow from the field of a known hairstyle and compare with it.

For each held-out procedural style: voxelize the true strands, grow from that
field (ours and the simple grower, the same roots), and score the grown
strands against the truth. ``hairsketch eval growth`` prints the mean over
the styles as one table.

**Held-out styles**: :func:`~hairsketch.strands.styles.held_out.held_out_styles`.

**Scores** (lengths in cells of the box):

- *coverage*: the fraction of occupied true cells that the re-voxelized
  grown strands pass through; *IoU*: of the two occupancies;
- *angular error*: mean angle (degrees) between the true and the
  re-voxelized grown field, over the true occupied cells the grown strands
  cover (the uncovered ones are what coverage counts);
- *strand precision / recall / F1* at ``(r, a)``: both resampled to one
  vertex per cell of arc length; a grown vertex counts when a true vertex
  lies within ``r`` cells whose tangent is within ``a`` degrees (same
  root-to-tip sense), and the other way round for recall (cKDTree, the 16
  nearest; at most ``max_points`` random vertices each way);
- *length ratio*: mean grown length over mean true length; *full length*:
  the fraction of grown strands at least 90 % as long as the true strand
  whose root is nearest (within 2 cells; others are not counted);
- *curvature*: mean turning angle per cell of arc length (resampled as
  above, interior vertices), grown and true.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.frame import FULL, Box
from hairsketch.core.raster import voxelize
from hairsketch.core.strands import Strands, resample_spacing
from hairsketch.strands.styles.held_out import HELD_OUT_SEED, held_out_styles

__all__ = [
    "HELD_OUT_SEED",
    "THRESHOLDS",
    "evaluate_growth",
    "format_table",
    "held_out_styles",
    "resample_spacing",
    "score_growth",
]

#: (distance in cells, angle in degrees) of the strand precision / recall.
THRESHOLDS = ((1.0, 20.0), (2.0, 30.0), (3.0, 40.0))


def _occupied(field_: np.ndarray) -> np.ndarray:
    return np.einsum("cdhw,cdhw->dhw", field_, field_) >= 0.5


def _matched(a: Strands, b: Strands, cell: float, rng, max_points: int) -> np.ndarray:
    """(T, M) bool: for M sampled vertices of ``a``, a vertex of ``b`` within each threshold."""
    pa, ta = a.points.astype(np.float64), a.tangents.astype(np.float64)
    if len(pa) > max_points:
        pick = rng.choice(len(pa), max_points, replace=False)
        pa, ta = pa[pick], ta[pick]
    if len(b.points) == 0 or len(pa) == 0:
        return np.zeros((len(THRESHOLDS), len(pa)), dtype=bool)
    r_max = max(r for r, _ in THRESHOLDS) * cell
    dist, idx = cKDTree(b.points).query(pa, k=16, distance_upper_bound=r_max)
    found = np.isfinite(dist)
    tb = b.tangents[np.where(found, idx, 0)].astype(np.float64)
    cos = np.einsum("mkc,mc->mk", tb, ta)
    out = []
    for r, ang in THRESHOLDS:
        ok = found & (dist <= r * cell) & (cos >= np.cos(np.radians(ang)))
        out.append(ok.any(axis=1))
    return np.stack(out)


def _mean_curvature(s: Strands, cell: float) -> float:
    k = s.curvature
    interior = np.ones(s.n_points, dtype=bool)
    interior[s.offsets[:-1]] = False
    interior[s.offsets[1:] - 1] = False
    return float(k[interior].mean() * cell) if interior.any() else 0.0


def score_growth(
    truth: Strands, grown: Strands, box: Box = FULL, true_field=None, seed: int = 0, max_points: int = 200_000
) -> dict:
    """All scores of ``grown`` against ``truth`` (see the module doc) as a flat dict of floats.

    true_field : the voxelized truth (computed when None)
    """
    cell = box.cell
    tf = voxelize(truth, box) if true_field is None else true_field
    gf = voxelize(grown, box)
    occ_t, occ_g = _occupied(tf), _occupied(gf)
    both = occ_t & occ_g
    cos = np.clip(np.einsum("cdhw,cdhw->dhw", tf, gf)[both], -1.0, 1.0)
    out = {
        "coverage": float(both.sum() / max(occ_t.sum(), 1)),
        "angle": float(np.degrees(np.arccos(cos)).mean()) if cos.size else 90.0,
        "iou": float(both.sum() / max((occ_t | occ_g).sum(), 1)),
    }
    rt, rg = resample_spacing(truth, cell), resample_spacing(grown, cell)
    rng = np.random.default_rng(seed)
    prec, rec = _matched(rg, rt, cell, rng, max_points), _matched(rt, rg, cell, rng, max_points)
    for (r, a), p_ok, r_ok in zip(THRESHOLDS, prec, rec, strict=True):
        p = float(p_ok.mean()) if p_ok.size else 0.0
        q = float(r_ok.mean()) if r_ok.size else 0.0
        tag = f"{r:g}c{a:g}"
        out[f"precision@{tag}"], out[f"recall@{tag}"] = p, q
        out[f"f1@{tag}"] = 2 * p * q / (p + q) if p + q > 0 else 0.0
    lt, lg = truth.lengths, grown.lengths
    out["length_ratio"] = float(lg.mean() / lt.mean()) if len(lg) and len(lt) else 0.0
    if len(grown) and len(truth):
        d, j = cKDTree(truth.roots).query(grown.roots)
        near = d <= 2 * cell
        out["full_length"] = float((lg[near] >= 0.9 * lt[j[near]]).mean()) if near.any() else 0.0
    else:
        out["full_length"] = 0.0
    out["curvature"] = _mean_curvature(rg, cell)
    out["curvature_true"] = _mean_curvature(rt, cell)
    return out


@dataclass
class GrowthEvaluation:
    """Per-style scores of each grower, and the evaluation settings."""

    styles: list[tuple[str, int]]
    scores: dict[str, list[dict]] = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    def mean(self, grower: str) -> dict:
        rows = self.scores[grower]
        return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


def evaluate_growth(
    n_styles: int = 20,
    seed: int = 0,
    n_strands: int = 10000,
    n_vertices: int = 100,
    box: Box = FULL,
    log=None,
) -> GrowthEvaluation:
    """Score ours and the simple grower on ``n_styles`` held-out styles (see the module doc).

    n_strands : strands per true style, and roots per grown style
    log : optional ``print``-like callable for per-style progress
    """
    from hairsketch.core.bust import Bust
    from hairsketch.strands.growth import GrowthConfig, grow_strands
    from hairsketch.strands.simple_grower import simple_grow_strands
    from hairsketch.strands.styles import generate_style

    if n_styles < 1:
        raise ValueError(f"the evaluation needs at least one style, got {n_styles}")
    bust = Bust.default()
    config = GrowthConfig(n_roots=int(n_strands), seed=int(seed))
    growers = {"ours": grow_strands, "simple": simple_grow_strands}
    ev = GrowthEvaluation(held_out_styles(n_styles, seed), {k: [] for k in growers})
    ev.settings = {
        "n_styles": n_styles,
        "seed": seed,
        "n_strands": n_strands,
        "n_vertices": n_vertices,
        "box": box.shape,
    }
    for i, (family, style_seed) in enumerate(ev.styles):
        truth, _ = generate_style(family, style_seed, int(n_strands), int(n_vertices), bust)
        tf = voxelize(truth, box)
        for name, grow in growers.items():
            t0 = time.perf_counter()
            grown = grow(tf, bust, config)
            dt = time.perf_counter() - t0
            s = score_growth(truth, grown, box, tf, seed=i)
            s["time"], s["strands"] = dt, float(len(grown))
            ev.scores[name].append(s)
        if log is not None:
            o, b = ev.scores["ours"][-1], ev.scores["simple"][-1]
            log(
                f"[{i + 1}/{n_styles}] {family} {style_seed}: coverage {o['coverage']:.3f} / "
                f"{b['coverage']:.3f}, F1@2c30 {o['f1@2c30']:.3f} / {b['f1@2c30']:.3f} (ours / simple)"
            )
    return ev


_ROWS = [
    ("coverage", "coverage of true occupied cells", "{:.3f}", ">= 0.90"),
    ("angle", "mean angular error (deg)", "{:.2f}", "<= 12"),
    ("iou", "occupancy IoU", "{:.3f}", ""),
]
_ROWS += [
    (
        f"{m}@{r:g}c{a:g}",
        f"strand {m} ({r:g} cell{'s' if r > 1 else ''}, {a:g} deg)",
        "{:.3f}",
        ">= 0.80" if (m == "f1" and r == 2) else "",
    )
    for r, a in THRESHOLDS
    for m in ("precision", "recall", "f1")
]
_ROWS += [
    ("length_ratio", "mean length / true mean length", "{:.3f}", ""),
    ("full_length", "strands reaching 90% of their true length", "{:.3f}", ""),
    ("curvature", "mean curvature (rad/cell)", "{:.4f}", ""),
    ("curvature_true", "true mean curvature (rad/cell)", "{:.4f}", ""),
    ("strands", "strands grown", "{:.0f}", ""),
    ("time", "growth time (s)", "{:.3f}", ""),
]


def format_table(ev: GrowthEvaluation) -> str:
    """The mean scores of ours beside the simple grower, as a markdown table."""
    ours, simple = ev.mean("ours"), ev.mean("simple")
    lines = ["| metric | ours | simple grower | target |", "|---|---|---|---|"]
    for key, label, fmt, target in _ROWS:
        lines.append(f"| {label} | {fmt.format(ours[key])} | {fmt.format(simple[key])} | {target} |")
    return "\n".join(lines)
