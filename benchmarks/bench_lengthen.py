"""How lengthened hair runs: the lengthen tool x FACTOR on the shipped build of the front bob and on
procedural styles (hairsketch/tools/lengthen.py).

Per hair: the share of the extensions' segments that stand in the air (more than 1.2 cm off the
bust) and run more than 45 degrees from straight down (hair standing out instead of falling), and
the median curvature (rad / unit) of the extensions against the strands' last 40% (a curl keeps
curling). ``--png`` writes front and side renders before and after.

    .venv/bin/python benchmarks/bench_lengthen.py [--factor 1.6] [--png out.png]
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.sketch import Sketch
from hairsketch.pipeline import build_single_view
from hairsketch.strands.growth import GrowthConfig
from hairsketch.strands.styles import generate_style
from hairsketch.tools.lengthen import lengthen_strands


def extension_figures(before, after, bust) -> tuple[float, float, float]:
    """(standing share, extension curvature, tail curvature) of ``after`` = ``before`` lengthened."""
    n0 = before.counts[after.strand_index]
    local = np.arange(after.n_points) - after.offsets[after.strand_index]
    new = local >= n0
    seg = np.diff(after.points.astype(np.float64), axis=0)
    m = (after.strand_index[1:] == after.strand_index[:-1]) & new[1:]
    d = seg[m] / np.maximum(np.linalg.norm(seg[m], axis=1, keepdims=True), 1e-12)
    mid = 0.5 * (after.points[1:][m] + after.points[:-1][m]).astype(np.float64)
    standing = float(((d[:, 1] > -0.7) & (bust.sdf(mid) > 0.015)).mean()) if m.any() else 0.0
    k = after.curvature
    tail = (local >= 0.6 * n0) & ~new
    return standing, float(np.median(k[new])), float(np.median(k[tail]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factor", type=float, default=1.6)
    ap.add_argument("--png", help="renders before and after")
    args = ap.parse_args()
    bust = Bust.default()
    bob = build_single_view(Sketch.load("samples/sketches/front_bob.json"), growth=GrowthConfig(n_roots=4000))
    hairs = [("front bob (shipped build)", bob.strands)]
    hairs += [
        (f, generate_style(f, 7, 2000, 100, bust)[0])
        for f in ("spiral_curls", "long_curly", "loose_waves", "pixie")
    ]
    print(
        f"| hair x{args.factor:g} | extension standing off the bust, not falling "
        "| extension curvature | the strands' last 40% |"
    )
    print("|---|---|---|---|")
    tiles, labels = [], []
    for name, hair in hairs:
        out = lengthen_strands(hair, args.factor, bust=bust)
        standing, k_new, k_tail = extension_figures(hair, out, bust)
        print(f"| {name} | {100 * standing:.1f}% | {k_new:.1f} | {k_tail:.1f} |")
        if args.png:
            tiles += [
                render(x, bust, v, RenderConfig(size=320)) for x in (hair, out) for v in (View(), View(90.0))
            ]
            labels += [name, "side", f"x{args.factor:g}", "side"]
    if args.png:
        save_png(args.png, side_by_side(tiles, labels))
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
