"""docs/images/all_views_case.png: one build from the front, the side and the back beside its truth,
with what the all-views metrics count drawn over it.

    .venv/bin/python benchmarks/figure_all_views.py --index 4 [--split val] [--data /work/data/v2] [-o PATH]

Sample ``--index`` of the ``--split`` (default test) is built from its own sketch in its own
view; top row the built strands (CPU renderer, 256 px), bottom row the true
ones. Over the built hair: red, the scalp pixels the truth covers and the
build leaves bare; cyan, the gaps that count as see-through
(:mod:`hairsketch.eval.all_views`). Each label gives the view's figures.
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import save_png, side_by_side, tint
from hairsketch.core.render import RenderConfig, render
from hairsketch.dataset.reader import Dataset
from hairsketch.eval.all_views import VIEWS, gap_pixels, render_views, scalp_pixels, score_build
from hairsketch.pipeline import build_from_maps
from hairsketch.strands.styles import generate_style


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="/work/data/v2")
    parser.add_argument("--index", type=int, default=0, help="sample of --split")
    parser.add_argument("--split", default="test", help="the dataset split (test, val, ...)")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("-o", "--out", default="docs/images/all_views_case.png")
    args = parser.parse_args()
    ds = Dataset(args.data, args.split)
    bust = Bust.default()
    cfg = ds.manifest["config"]
    s = ds[args.index]
    rec = s["record"]
    view = View.from_dict(rec["view"])
    built = build_from_maps(s["sketch"], s["sketch_mask"], view, bust)
    true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
    tv = render_views(true, bust)
    gv = render_views(built.strands, bust)
    row = score_build(built, true, bust, tv)
    rc = RenderConfig(size=args.size)
    top, bottom, labels_top, labels_bottom = [], [], [], []
    for name, v in VIEWS.items():
        body, scalp = scalp_pixels(bust, v)
        g, t = gv[name].maps.mask, tv[name].maps.mask
        img = render(built.strands, bust, v, rc)
        img = tint(img, scalp & t & ~g, (230, 40, 40))
        img = tint(img, gap_pixels(g, body) & t, (40, 220, 230))
        top.append(img)
        bottom.append(render(true, bust, v, rc))
        labels_top.append(
            f"built {name}: bare {row[name + '|bare_scalp']:.2f}, gaps {row[name + '|see_through']:.3f}"
        )
        labels_bottom.append(f"true {name} (IoU {row[name + '|iou']:.2f})")
    print(
        f"{rec['family']} #{rec['style']}, {rec['sketch_kind']} sketch at yaw {view.yaw:.0f}: "
        + ", ".join(f"{k} {v:.3f}" for k, v in row.items())
    )
    pic = np.concatenate([side_by_side(top, labels_top), side_by_side(bottom, labels_bottom)], axis=0)
    save_png(args.out, pic)
    print(f"wrote {args.out}; curvature ratio {row['curvature_ratio']:.2f}")


if __name__ == "__main__":
    main()
