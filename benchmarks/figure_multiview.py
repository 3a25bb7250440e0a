"""docs/images/multiview.png: a front build lengthened from the side with V2VNet, and its figures.

    .venv/bin/python benchmarks/figure_multiview.py [--sketch samples/sketches/front_bob.json]
        [--extra 20] [-o docs/images/multiview.png]

Runs :func:`hairsketch.eval.multiview.longer_from_the_side` with the shipped
weights and 10,000 roots, prints its figures as a table and draws: the
side sketch (mask and strokes over the old silhouette), the hair from the
side before and after the update, and from the front before and after.
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import orientation_to_rgb, save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.sketch import Sketch
from hairsketch.eval.multiview import longer_from_the_side


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sketch", default="samples/sketches/front_bob.json")
    parser.add_argument("--extra", type=int, default=20, help="pixels added below the back of the hair")
    parser.add_argument("-o", "--out", default="docs/images/multiview.png")
    args = parser.parse_args()
    r = longer_from_the_side(Sketch.load(args.sketch), extra=args.extra, roots=10000)
    print("| figure | before | after |\n|---|---|---|")
    print(
        f"| side view: added region covered | {r['side_coverage_before']:.3f} | "
        f"{r['side_coverage_after']:.3f} |"
    )
    print(
        f"| side view: lowest hair row behind the head (px) | {r['side_bottom_before']:.1f} | "
        f"{r['side_bottom_after']:.1f} |"
    )
    print(f"| front view: old hair mask still covered | | {r['front_kept']:.3f} |")
    print(f"| front view: mask IoU after vs before | | {r['front_iou']:.3f} |")
    print(f"| front view: orientation change (deg) | | {r['front_angle']:.2f} |")
    bust, side, rc = Bust.default(), View(90.0), RenderConfig(size=256)
    sketch_map, mask = r["sketch"].rasterize(128)
    pic = orientation_to_rgb(sketch_map, mask)
    pic = np.kron(pic, np.ones((2, 2, 1), np.uint8))
    pics = [pic] + [render(r[k], bust, v, rc) for v in (side, View()) for k in ("before", "after")]
    labels = ["side sketch", "side, before", "side, after (V2VNet)", "front, before", "front, after"]
    save_png(args.out, side_by_side(pics, labels))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
