"""``hairsketch data compare A B``: how alike two collections of hairstyles are.

A collection is either a generator spec, ``gen:VERSION[:N[:SEED]]`` (the first
``N`` styles a dataset build of that version would grow, default 51, seed 0),
or a folder of USC-HairSalon ``.data`` files (``.hair`` and ``.obj`` too).

For two styles ``a`` and ``b`` the *strand distance* ``d(a, b)`` is the mean,
over ``a``'s strands (a fixed random subset), of the mean distance between the
100 equal-arc points of the strand and those of ``b``'s strand with the nearest
root. Each style of A has a *nearest-style distance* to B, ``min_b d(a, b)``, and
the other way round; *covered* is the share of A's styles whose nearest style
(A itself left out) lies in B rather than in A. Alongside: per-strand length
and curliness (path length over chord) and per-style drape (the share of the
tips below the shoulders that lie in front of them) for both collections,
side by side, with a histogram PNG.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.strands import Strands

__all__ = ["Collection", "load_collection", "compare", "format_compare", "compare_plot", "style_distance"]

#: Points each strand is resampled to.
POINTS = 100


@dataclass(frozen=True)
class Collection:
    """Styles reduced to what the comparison needs."""

    name: str
    labels: tuple[str, ...]
    curves: tuple[np.ndarray, ...]
    """Per style (S, POINTS, 3) float32 resampled strands."""
    lengths: tuple[np.ndarray, ...]
    """Per style (S,) arc lengths of those strands."""
    curliness: tuple[np.ndarray, ...]
    """Per style (S,) path length / chord."""
    drape: np.ndarray
    """(styles,) share of tips below the shoulders in front of them; NaN when none is below."""


def _reduce(strands: Strands, rng: np.random.Generator, per_style: int):
    from hairsketch.strands.styles.drape import SHOULDER_Y, SHOULDER_Z

    keep = np.flatnonzero(strands.counts >= 2)
    if keep.size == 0:
        raise ValueError("a style without strands of two or more vertices")
    tips = strands.tips[keep]
    low = tips[:, 1] < SHOULDER_Y
    drape = float(np.mean(tips[low, 2] > SHOULDER_Z)) if low.any() else float("nan")
    pick = np.sort(rng.choice(keep, size=min(per_style, keep.size), replace=False))
    sub = strands.subset(pick)
    curve = sub.resampled(POINTS).points.reshape(len(pick), POINTS, 3).astype(np.float32)
    length = sub.lengths.astype(np.float64)
    chord = np.linalg.norm(curve[:, -1] - curve[:, 0], axis=1)
    curly = length / np.maximum(chord, 1e-6)
    return curve, length, np.minimum(curly, 50.0), drape


def load_collection(spec: str, per_style: int = 300, n_strands: int = 3000, quiet: bool = True) -> Collection:
    """A generator spec (``gen:2:51:0``) or a folder of strand files, reduced for :func:`compare`."""
    from hairsketch.progress import Progress

    rng = np.random.default_rng(0)
    items = []
    if spec.startswith("gen:"):
        parts = spec.split(":")[1:]
        try:
            version = int(parts[0].lstrip("v"))
            n = int(parts[1]) if len(parts) > 1 else 51
            seed = int(parts[2]) if len(parts) > 2 else 0
        except (ValueError, IndexError):
            raise ValueError(f"{spec!r}: a generator spec is gen:VERSION[:N[:SEED]], e.g. gen:2:51") from None
        if version not in (1, 2) or n < 1 or len(parts) > 3:
            raise ValueError(f"{spec!r}: a generator spec is gen:VERSION[:N[:SEED]] with VERSION 1 or 2")
        from hairsketch.dataset.build import BuildConfig, plan_styles
        from hairsketch.strands.styles import generate_style

        plan = plan_styles(BuildConfig.preset(version, styles=n, seed=seed))

        def grow(p):
            return generate_style(p["family"], p["seed"], n_strands)[0]

        items = [(f"{p['family']}#{p['style']}", lambda p=p: grow(p)) for p in plan]
    else:
        root = Path(spec)
        if not root.is_dir():
            raise ValueError(f"{spec}: neither a folder of strand files nor a generator spec gen:VERSION[:N]")
        files = sorted(f for f in root.iterdir() if f.suffix.lower() in (".data", ".hair", ".obj"))
        if not files:
            raise ValueError(f"{spec}: no .data, .hair or .obj strand files in the folder")
        from hairsketch.strands.io import load_strands

        items = [(f.stem, lambda f=f: load_strands(f)) for f in files]
    out = []
    with Progress(len(items), "styles", f"reading {spec}", enabled=not quiet) as bar:
        for label, make in items:
            out.append((label, *_reduce(make(), rng, per_style)))
            bar.update(1)
    labels, curves, lengths, curly, drape = zip(*out, strict=True)
    return Collection(spec, labels, curves, lengths, curly, np.asarray(drape, np.float64))


def style_distance(a: np.ndarray, b: np.ndarray, b_tree: cKDTree | None = None) -> float:
    """Mean over ``a``'s strands of the mean point distance to ``b``'s strand with the nearest root.

    a, b : (S, POINTS, 3) resampled strands
    """
    tree = b_tree if b_tree is not None else cKDTree(b[:, 0])
    _, j = tree.query(a[:, 0])
    return float(np.linalg.norm(a - b[j], axis=2).mean())


def _distances(x: Collection, y: Collection) -> np.ndarray:
    trees = [cKDTree(c[:, 0]) for c in y.curves]
    return np.array(
        [[style_distance(a, b, t) for b, t in zip(y.curves, trees, strict=True)] for a in x.curves]
    )


def compare(a: Collection, b: Collection) -> dict:
    """Nearest-style distances both ways, coverage, and the length / curliness / drape samples."""
    ab, ba = _distances(a, b), _distances(b, a)
    aa, bb = _distances(a, a), _distances(b, b)
    np.fill_diagonal(aa, np.inf)
    np.fill_diagonal(bb, np.inf)
    near_ab, near_ba = ab.min(1), ba.min(1)
    out = {
        "a": a.name,
        "b": b.name,
        "styles": (len(a.labels), len(b.labels)),
        "nearest_ab": near_ab,
        "nearest_ba": near_ba,
        "covered_ab": float(np.mean(near_ab < aa.min(1))) if len(a.labels) > 1 else float("nan"),
        "covered_ba": float(np.mean(near_ba < bb.min(1))) if len(b.labels) > 1 else float("nan"),
        "worst_ba": [b.labels[i] for i in np.argsort(-near_ba)[:5]],
        "worst_ab": [a.labels[i] for i in np.argsort(-near_ab)[:5]],
    }
    for key in ("lengths", "curliness"):
        out[key] = (np.concatenate(getattr(a, key)), np.concatenate(getattr(b, key)))
    out["drape"] = (a.drape, b.drape)
    return out


def _q(x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "n/a"
    p = np.percentile(x, [10, 50, 90])
    return f"{x.mean():.3f} ({p[0]:.3f} / {p[1]:.3f} / {p[2]:.3f})"


def format_compare(r: dict) -> str:
    """A Markdown table of the comparison (mean, then 10th / 50th / 90th percentiles)."""
    a, b = r["a"], r["b"]
    da, db = r["drape"]
    rows = [
        ("styles", str(r["styles"][0]), str(r["styles"][1])),
        ("nearest-style distance to the other (units)", _q(r["nearest_ab"]), _q(r["nearest_ba"])),
        ("share whose nearest style is in the other", f"{r['covered_ab']:.2f}", f"{r['covered_ba']:.2f}"),
        ("strand length (units)", _q(r["lengths"][0]), _q(r["lengths"][1])),
        ("curliness (path / chord)", _q(r["curliness"][0]), _q(r["curliness"][1])),
        ("drape (front share of tips below the shoulders)", _q(da), _q(db)),
        (
            "styles with tips below the shoulders",
            f"{np.isfinite(da).mean():.2f}",
            f"{np.isfinite(db).mean():.2f}",
        ),
        ("farthest from the other", ", ".join(r["worst_ab"][:3]), ", ".join(r["worst_ba"][:3])),
    ]
    lines = [f"| | A: `{a}` | B: `{b}` |", "|---|---|---|"]
    lines += [f"| {k} | {x} | {y} |" for k, x, y in rows]
    return "\n".join(lines)


def compare_plot(r: dict, path: str | os.PathLike | None = None, bins: int = 24) -> np.ndarray:
    """Histograms of length, curliness, drape and nearest-style distance, A and B overlaid."""
    from PIL import Image, ImageDraw

    from hairsketch.core.plot import PALETTE

    panels = [
        ("strand length (units)", *r["lengths"], None),
        ("curliness (path / chord)", *r["curliness"], (1.0, 3.0)),
        ("drape (front share, per style)", *r["drape"], (0.0, 1.0)),
        ("nearest-style distance", r["nearest_ab"], r["nearest_ba"], None),
    ]
    w, h, pad = 360, 240, 34
    img = Image.new("RGB", (w * len(panels), h + 22), "white")
    draw = ImageDraw.Draw(img)
    for k, (title, xa, xb, rng) in enumerate(panels):
        xa, xb = xa[np.isfinite(xa)], xb[np.isfinite(xb)]
        both = np.concatenate([xa, xb])
        if both.size == 0:
            continue
        lo, hi = rng if rng else (float(both.min()), float(np.percentile(both, 99.5)))
        hi = hi if hi > lo else lo + 1e-6
        edges = np.linspace(lo, hi, bins + 1)
        ha = np.histogram(np.clip(xa, lo, hi), edges)[0] / max(len(xa), 1)
        hb = np.histogram(np.clip(xb, lo, hi), edges)[0] / max(len(xb), 1)
        top = max(ha.max(), hb.max(), 1e-9)
        x0, x1, y0, y1 = k * w + pad, (k + 1) * w - 10, 24, h - 20
        bw = (x1 - x0) / bins
        for i in range(bins):
            for j, (hist, col) in enumerate(((ha, PALETTE[0]), (hb, PALETTE[1]))):
                bx = x0 + i * bw + j * bw / 2
                draw.rectangle([bx, y1 - (y1 - y0) * hist[i] / top, bx + bw / 2 - 1, y1], fill=col)
        draw.line([x0, y1, x1, y1], fill="black")
        draw.text((x0, 6), title, fill="black")
        draw.text((x0, y1 + 4), f"{lo:.3g}", fill="black")
        draw.text((x1 - 30, y1 + 4), f"{hi:.3g}", fill="black")
    draw.text((8, h + 4), f"blue: A {r['a']}    red: B {r['b']}", fill="black")
    arr = np.asarray(img)
    if path is not None:
        from hairsketch.core.images import save_png

        save_png(path, arr)
    return arr
