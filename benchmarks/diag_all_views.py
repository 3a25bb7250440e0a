"""Quick all-views diagnostics of the single-view build against the truth (issue 18).

    .venv/bin/python benchmarks/diag_all_views.py SPLIT N OUT_PREFIX [--pictures] [--data=/work/data/v2]

For the first N front-view samples of dataset v2's SPLIT (their traced,
hand-drawn-like or partial sketch and its lasso mask), S2ONet runs once and
the rest of the build runs with the settings before issue 18 ("old") and the
defaults ("new"). Each is compared with the true strands in the front, side
(yaw 90) and back (yaw 180) views on 256 px z-buffered masks:

* bare: the share of the visible scalp pixels the true hair covers and the grown does not;
* see: enclosed holes of the grown silhouette (with the bust) over its area;
* miss_bg: true hair pixels off the bust that the grown hair lacks, over the true hair's;
* iou: the two masks;
* hem_g / hem_t: the back view's lowest hair edge, mean distance (px) from its 9-column
  running median, grown and true;
* curv_ratio: grown over true length-weighted turning per HALF cell, resampled at half a cell.

Prints one JSON line per style and setting, then the means (all, and not traced);
``--pictures`` writes OUT_PREFIX_{setting}_{style}_{family}.png (grown above, true below,
front / side / back). A stopgap until the all-views evaluation.
"""

import json
import sys

import numpy as np
from PIL import Image
from scipy import ndimage

from hairsketch.core.bust import Bust, scalp_mask
from hairsketch.core.frame import View
from hairsketch.core.raster import hair_maps
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.strands import Strands
from hairsketch.dataset.reader import Dataset
from hairsketch.models.contour import ContourConfig
from hairsketch.pipeline import build_from_maps, build_from_orientation
from hairsketch.strands.growth import GrowthConfig
from hairsketch.strands.styles import generate_style

VIEWS = {"front": View(), "side": View(90.0, 0.0, 0.0), "back": View(180.0, 0.0, 0.0)}
CELL = 0.01134388


def curv(st: Strands, ds=0.5 * CELL):
    """length-weighted mean turning per unit length at spacing ds (rad per HALF cell)."""
    L = st.lengths
    k = np.clip(np.ceil(L / ds).astype(int) + 1, 3, 400)
    b = (np.ceil(k / 4) * 4).astype(int)
    tot_t, tot_l = 0.0, 0.0
    for n in np.unique(b):
        idx = np.flatnonzero((b == n) & (L > 2 * CELL))
        if not len(idx):
            continue
        p = st.subset(idx).resampled(int(n)).points.reshape(len(idx), n, 3).astype(np.float64)
        a, c = p[:, 1:-1] - p[:, :-2], p[:, 2:] - p[:, 1:-1]
        la, lc = np.linalg.norm(a, axis=-1), np.linalg.norm(c, axis=-1)
        cos = (a * c).sum(-1) / np.maximum(la * lc, 1e-18)
        tot_t += np.arccos(np.clip(cos, -1, 1)).sum()
        tot_l += L[idx].sum()
    return tot_t / max(tot_l, 1e-12) * CELL


def scalp_pixels(bust, view, size):
    z = bust.front_z(view, size)
    hit = np.isfinite(z)
    v, u = np.nonzero(hit)
    from hairsketch.core.frame import FULL as B

    # pixel centres -> world (view space) -> canonical
    uv = np.stack([u + 0.5, v + 0.5], 1)
    xy = B.pixel_to_world_xy(uv, size)
    pts = np.concatenate([xy[:, :2], z[v, u][:, None]], 1)
    w = view.unapply(pts)
    out = np.zeros_like(hit)
    out[v, u] = scalp_mask(w)
    return hit, out


def hem(mask):
    rows = np.arange(mask.shape[0])[:, None]
    has = mask.any(0)
    low = np.where(mask, rows, -1).max(0).astype(float)
    low[~has] = np.nan
    return low


def hem_rough(mask):
    low = hem(mask)
    ok = ~np.isnan(low)
    if ok.sum() < 10:
        return np.nan
    f = ndimage.median_filter(np.where(ok, low, 0), size=9)
    return float(np.abs(low - f)[ok].mean())


def metrics(grown, true, bust, size=256):
    row = {}
    for name, view in VIEWS.items():
        occ = bust.front_z(view, size)
        g = hair_maps(grown.rotated(view), size=size, occluder_z=occ).mask
        t = hair_maps(true.rotated(view), size=size, occluder_z=occ).mask
        bustm, sc = scalp_pixels(bust, view, size)
        # hair over the bust counts only where the hair is in front (occluder test done in hair_maps)
        want = sc & t
        row[f"{name}|bare"] = float((want & ~g).sum() / max(want.sum(), 1))
        filled = ndimage.binary_fill_holes(g | bustm)
        holes = filled & ~g & ~bustm
        row[f"{name}|see"] = float(holes.sum() / max(g.sum(), 1))
        row[f"{name}|miss_bg"] = float((t & ~g & ~bustm).sum() / max(t.sum(), 1))
        row[f"{name}|iou"] = float((g & t).sum() / max((g | t).sum(), 1))
        if name == "back":
            row["hem_g"], row["hem_t"] = hem_rough(g), hem_rough(t)
    row["curv_ratio"] = curv(grown) / max(curv(true), 1e-9)
    return row


def picture(grown, true, bust, path, size=192):
    cfg = RenderConfig(size=size, supersample=1)
    tiles = []
    for st in (grown, true):
        tiles.append(np.concatenate([render(st, bust, v, cfg) for v in VIEWS.values()], 1))
    Image.fromarray(np.concatenate(tiles, 0)).save(path)


SETTINGS = {
    "old": (GrowthConfig(scalp_reach=None, end_level=None), ContourConfig(trim_back=True, fill_depth=None)),
    "new": (GrowthConfig(), ContourConfig()),
}


def main():
    split, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    names = list(SETTINGS)
    pics = "--pictures" in sys.argv[4:]
    data = next((a.split("=", 1)[1] for a in sys.argv[4:] if a.startswith("--data=")), "/work/data/v2")
    ds = Dataset(data, split)
    bust = Bust.default()
    cfg = ds.manifest["config"]
    fronts = [i for i, r in enumerate(ds.records) if r["view_index"] == 0 and r["view"]["yaw"] == 0.0][:n]
    rows = {k: [] for k in names}
    for i in fronts:
        s = ds[i]
        rec = s["record"]
        b0 = build_from_maps(s["sketch"], s["sketch_mask"], View(), bust)
        true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
        for name in names:
            g, c = SETTINGS[name]
            b = build_from_orientation(b0.orientation, s["sketch_mask"], View(), bust, growth=g, contour=c)
            r = metrics(b.strands, true, bust)
            r.update(
                family=rec["family"],
                kind=rec["sketch_kind"],
                t_growth=b.timings["growth"],
                t_contour=b.timings["contour"],
                n=len(b.strands),
            )
            rows[name].append(r)
            print(
                name,
                json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()}),
                flush=True,
            )
            if pics:
                picture(b.strands, true, bust, f"{out}_{name}_{rec['style']:03d}_{rec['family']}.png")
    for name in names:
        rr = rows[name]
        keys = [k for k in rr[0] if isinstance(rr[0][k], float)]
        print("MEAN", name, json.dumps({k: round(float(np.nanmean([r[k] for r in rr])), 4) for k in keys}))
        hand = [r for r in rr if r["kind"] != "traced"]
        if hand:
            print(
                "HAND", name, json.dumps({k: round(float(np.nanmean([r[k] for r in hand])), 4) for k in keys})
            )


if __name__ == "__main__":
    main()
