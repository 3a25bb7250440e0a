"""docs/images/update.png: a dataset sample's Update, its mask joined to the silhouette or in full.

    .venv/bin/python benchmarks/figure_update.py [--data data/v2] [--split val] [--index 21]
        [-o docs/images/update.png]

The sample's style is built from its first view's sketch (a first build), then
updated from the sample's own sketch in its view, with ``outline="add"`` (the
Update until stop 22: the mask joins the current silhouette, a sketch only adds)
and ``outline="full"`` (shipped: the mask is the hair's outline in that view).
Rows: front, side and back; columns: the true hair, the first build, the two
Updates. The sample must not be a style's first view.
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.dataset.reader import Dataset
from hairsketch.pipeline import build_from_maps, update_from_maps
from hairsketch.strands.styles import generate_style

VIEWS = (("front", View()), ("side", View(90.0)), ("back", View(180.0)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/v2")
    parser.add_argument("--split", default="val")
    parser.add_argument("--index", type=int, default=21)
    parser.add_argument("-o", "--out", default="docs/images/update.png")
    args = parser.parse_args()
    ds, bust = Dataset(args.data, args.split), Bust.default()
    sample = ds[args.index]
    rec = sample["record"]
    if rec.get("view_index", 0) == 0:
        raise SystemExit(f"sample {args.index} is its style's first view: pick a later one")
    first = ds[args.index - rec["view_index"]]
    built = build_from_maps(
        first["sketch"], first["sketch_mask"], View.from_dict(first["record"]["view"]), bust
    )
    view = View.from_dict(rec["view"])
    hair = {
        "truth": generate_style(rec["family"], rec["seed"], **_sizes(ds), bust=bust)[0],
        "first build": built.strands,
    }
    for outline in ("add", "full"):
        up = update_from_maps(
            built.strands, sample["sketch"], sample["sketch_mask"], view, bust, outline=outline
        )
        hair[f"Update, {outline}"] = up.strands
    cfg = RenderConfig(size=256)
    rows = []
    for vname, v in VIEWS:
        rows.append(
            side_by_side([render(h, bust, v, cfg) for h in hair.values()], [f"{k}, {vname}" for k in hair])
        )
    save_png(args.out, np.concatenate(rows, 0))
    kind, yaw = rec["sketch_kind"], view.yaw
    print(
        f"{args.split} sample {args.index}: {rec['family']}, {kind} sketch at yaw {yaw:.0f}; wrote {args.out}"
    )


def _sizes(ds: Dataset) -> dict:
    cfg = ds.manifest["config"]
    return {"n_strands": cfg["n_strands"], "n_vertices": cfg["n_vertices"]}


if __name__ == "__main__":
    main()
