"""``hairsketch eval pipeline --all-views``: every sample of a split built from its own sketch
and view, scored from the front, the side and the back (:mod:`hairsketch.eval.all_views`).

Each sample (every view of every style of the split, in order) goes through
:func:`~hairsketch.pipeline.build_from_maps` with its stored ``sketch`` and
``sketch_mask`` (a traced sketch over the true mask, or a hand-drawn-like one
with its lasso: the record's ``sketch_kind``) in its own view. The true
strands are regenerated from the style's seed once per style. The table
gives the mean of each figure over all samples, per sketch kind and per yaw
bucket of the sketch's view (:func:`~hairsketch.dataset.samples.yaw_bucket`).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.dataset.reader import Dataset
from hairsketch.dataset.samples import yaw_bucket
from hairsketch.eval.all_views import VIEWS, render_views, score_build
from hairsketch.pipeline import build_from_maps, update_from_maps
from hairsketch.progress import Progress
from hairsketch.strands.styles import generate_style

__all__ = ["KINDS", "BUCKETS", "evaluate_all_views", "group_means", "format_all_views_table"]

KINDS = ("traced", "hand", "partial")
BUCKETS = ("front", "side", "back")


def evaluate_all_views(
    data: str | os.PathLike,
    limit: int | None = None,
    split: str = "test",
    s2o: str = "s2o",
    o2v: str = "o2v",
    quiet: bool = False,
    update: bool = False,
    v2v: str = "v2v",
) -> dict:
    """Score the first ``limit`` samples (all when None) of ``split`` (module doc): ``{"rows":
    [per-sample dicts of :func:`score_build` figures plus "index", "family", "kind", "bucket",
    "yaw", "t_build", "t_truth", "t_score"], "samples": n, "split", "data"}``.

    ``update``: every sample but a style's first view (view 0, the front) is scored as the
    multi-view step instead: the style is built from its first view's sketch, then updated from
    this sample's sketch in its view (:func:`~hairsketch.pipeline.update_from_maps`, V2VNet
    ``v2v``), and the update is scored (its strokes and drawn IoU against this sketch's own mask);
    each row adds the first build's figures as ``"first|KEY"``."""
    ds = Dataset(data, split)
    idx = list(range(len(ds)))[: limit if limit is not None else None]
    if update:
        idx = [i for i in idx if ds.records[i].get("view_index", 0) > 0]
    if not idx:
        raise ValueError(f"{data}: no {split} samples" + (" beyond a style's first view" if update else ""))
    bust = Bust.default()
    cfg = ds.manifest["config"]
    truth: dict = {}
    first: dict = {}
    rows: list[dict] = []
    label = "eval updates" if update else "eval all views"
    with Progress(len(idx), "samples", label, every=1.0, enabled=not quiet) as bar:
        for i in idx:
            s = ds[i]
            rec = s["record"]
            view = View.from_dict(rec["view"])
            if update and first.get("style") != rec["style"]:
                f = ds[i - rec["view_index"]]  # the style's first view: its samples are in view order
                fview = View.from_dict(f["record"]["view"])
                first = {
                    "style": rec["style"],
                    "built": build_from_maps(f["sketch"], f["sketch_mask"], fview, bust, s2o, o2v),
                }
            t0 = time.perf_counter()  # the build, or the update alone
            if update:
                res = update_from_maps(
                    first["built"].strands, s["sketch"], s["sketch_mask"], view, bust, s2o, v2v
                )
                built = replace(res, mask=res.drawn_mask)  # judged against the user's own outline
            else:
                built = build_from_maps(s["sketch"], s["sketch_mask"], view, bust, s2o, o2v)
            t1 = time.perf_counter()
            if truth.get("style") != rec["style"]:
                n, v = cfg["n_strands"], cfg["n_vertices"]
                strands, _ = generate_style(rec["family"], rec["seed"], n, v, bust)
                truth = {"style": rec["style"], "strands": strands, "views": render_views(strands, bust)}
                t_truth = time.perf_counter() - t1
            else:
                t_truth = float("nan")
            t2 = time.perf_counter()
            row = score_build(built, truth["strands"], bust, truth["views"])
            if update:
                if "score" not in first:
                    first["score"] = score_build(first["built"], truth["strands"], bust, truth["views"])
                row.update({f"first|{k}": v for k, v in first["score"].items()})
            row.update(
                index=i,
                family=rec["family"],
                kind=rec.get("sketch_kind", "traced"),
                bucket=yaw_bucket(view.yaw),
                yaw=view.yaw,
                t_build=t1 - t0,
                t_truth=t_truth,
                t_score=time.perf_counter() - t2,
            )
            rows.append(row)
            bar.update(1, note=f"{rec['family']} {row['kind']} {row['bucket']}: IoU {row['input|iou']:.2f}")
    return {"rows": rows, "samples": len(rows), "split": split, "data": str(data), "update": update}


def group_means(rows: list[dict]) -> dict[str, dict]:
    """``{"all": means, "kind=K": ..., "bucket=B": ...}``: the NaN-skipping mean of every float
    figure over each group of rows (groups with no rows are left out), plus ``"n"``."""
    keys = [k for k, v in rows[0].items() if isinstance(v, float) and k != "yaw"]
    groups = {"all": rows}
    groups.update({f"kind={k}": [r for r in rows if r["kind"] == k] for k in KINDS})
    groups.update({f"bucket={b}": [r for r in rows if r["bucket"] == b] for b in BUCKETS})
    out = {}
    for name, rs in groups.items():
        if not rs:
            continue
        m = {"n": len(rs)}
        for k in keys:
            v = np.array([r[k] for r in rs], np.float64)
            m[k] = float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
        out[name] = m
    return out


def _f(v: float, fmt: str) -> str:
    return "–" if not np.isfinite(v) else fmt.format(v)


#: The table's columns: (header, key, format); VIEW stands for each of front, side, back.
_DEFECTS = [
    ("bare scalp VIEW", "VIEW|bare_scalp", "{:.3f}"),
    ("see-through VIEW", "VIEW|see_through", "{:.3f}"),
    ("thin hair VIEW (true)", "VIEW|thin", "{:.3f}"),
    ("hem steps back (true)", None, None),
    ("tip lock (true)", None, None),
    ("curvature ratio", "curvature_ratio", "{:.2f}"),
]
_AGREEMENT = [
    ("input IoU (drawn) [the sketch's own]", None, None),
    ("input angle", "input|angle", "{:.1f}°"),
    ("strokes: map / field / strands", None, None),
    ("strokes inside the outline: strands (outside share) [the true hair's]", None, None),
    ("VIEW angle / IoU", None, None),
]


def _cells(m: dict, table) -> list[str]:
    out = []
    for head, key, fmt in table:
        if head == "hem steps back (true)":
            out.append(f"{_f(m['back|hem_steps'], '{:.3f}')} ({_f(m['back|hem_steps_true'], '{:.3f}')})")
        elif head == "tip lock (true)":
            out.append(f"{_f(m['tip_lock'], '{:.3f}')} ({_f(m['tip_lock_true'], '{:.3f}')})")
        elif head.startswith("input IoU"):
            own = f" [{_f(m['input|iou_sketch'], '{:.3f}')}]" if "input|iou_sketch" in m else ""
            out.append(f"{_f(m['input|iou'], '{:.3f}')} ({_f(m['input|iou_drawn'], '{:.3f}')}){own}")
        elif head.startswith("strokes inside"):
            true = f" [{_f(m['stroke|true_drawn'], '{:.1f}°')}]" if "stroke|true_drawn" in m else ""
            share = _f(m["stroke|outside"], "{:.2f}")
            out.append(f"{_f(m['stroke|strands_drawn'], '{:.1f}°')} ({share}){true}")
        elif head.startswith("strokes"):
            out.append(" / ".join(_f(m[f"stroke|{k}"], "{:.1f}°") for k in ("map", "field", "strands")))
        elif head.endswith("(true)") and "VIEW" in head:  # the build's figure (the truth's)
            out += [
                f"{_f(m.get(key.replace('VIEW', v), np.nan), fmt)} "
                f"({_f(m.get(key.replace('VIEW', v) + '_true', np.nan), fmt)})"
                for v in VIEWS
            ]
        elif head == "VIEW angle / IoU":
            out += [f"{_f(m[f'{v}|angle'], '{:.1f}°')} / {_f(m[f'{v}|iou'], '{:.3f}')}" for v in VIEWS]
        elif "VIEW" in key:
            out += [_f(m[key.replace("VIEW", v)], fmt) for v in VIEWS]
        else:
            out.append(_f(m[key], fmt))
    return out


def _headers(table) -> list[str]:
    out = []
    for head, _, _ in table:
        out += [head.replace("VIEW", v) for v in VIEWS] if "VIEW" in head else [head]
    return out


def format_all_views_table(ev: dict) -> str:
    """Two markdown tables (defects; agreement) with one row per group of :func:`group_means`."""
    groups = group_means(ev["rows"])
    how = (
        "each an Update from its own sketch in its own view of the build from its style's first view"
        if ev.get("update")
        else "each built from its own sketch in its own view"
    )
    lines = [
        f"all-views evaluation: {ev['samples']} samples of the {ev['split']} split of {ev['data']}, "
        f"{how}; front, side and back are yaw 0, 90, 180",
    ]
    for title, table in (("defects", _DEFECTS), ("agreement", _AGREEMENT)):
        heads = ["samples", "n", *_headers(table)]
        lines += ["", f"{title}:", "", "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
        for name, m in groups.items():
            lines.append("| " + " | ".join([name, str(m["n"]), *_cells(m, table)]) + " |")
    if ev.get("update"):
        heads = [
            "samples",
            "n",
            *(f"{v} IoU: first -> update" for v in VIEWS),
            *(f"see-through {v}" for v in VIEWS),
        ]
        lines += ["", "the first builds (each style's first view) against their updates:", ""]
        lines += ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
        for name, m in groups.items():
            cells = [f"{_f(m[f'first|{v}|iou'], '{:.3f}')} -> {_f(m[f'{v}|iou'], '{:.3f}')}" for v in VIEWS]
            cells += [
                f"{_f(m[f'first|{v}|see_through'], '{:.3f}')} -> {_f(m[f'{v}|see_through'], '{:.3f}')}"
                for v in VIEWS
            ]
            lines.append("| " + " | ".join([name, str(m["n"]), *cells]) + " |")
    t = groups["all"]
    lines += [
        "",
        f"per sample (s): build {t['t_build']:.2f}, truth {t['t_truth']:.2f} (once per style), "
        f"scoring {t['t_score']:.2f}",
    ]
    return "\n".join(lines)
