"""docs/images/pipeline.png: held-out sketches through the shipped networks, beside the true hair.

    .venv/bin/python benchmarks/figure_pipeline.py [--data data/half] [-o docs/images/pipeline.png]

For three test-split styles (front view): the traced sketch and mask, the
S2ONet map, the strands grown from the network's field alone (front), the
strands of the product's build (the contour constrains field and strands,
``models/contour.py``) from the front and the side, and the true strands
from the same two views (CPU renderer).
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import orientation_to_rgb, save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.dataset.reader import Dataset
from hairsketch.pipeline import build_from_maps
from hairsketch.strands.styles import generate_style

FAMILIES = ("long_wavy", "bob", "side_swept")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/half")
    parser.add_argument("-o", "--out", default="docs/images/pipeline.png")
    args = parser.parse_args()
    ds = Dataset(args.data, "test")
    bust = Bust.default()
    cfg = ds.manifest["config"]
    rows = []
    side = View(90.0, 0.0, 0.0)
    rc = RenderConfig(size=256)
    for fam in FAMILIES:
        i = next(k for k, r in enumerate(ds.records) if r["view_index"] == 0 and r["family"] == fam)
        s = ds[i]
        rec = s["record"]
        built = build_from_maps(s["sketch"], s["mask"], View(), bust)
        alone = build_from_maps(s["sketch"], s["mask"], View(), bust, contour=None)
        true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
        up = [
            np.kron(orientation_to_rgb(m, s["mask"]), np.ones((2, 2, 1), np.uint8))
            for m in (s["sketch"], built.orientation)
        ]
        pics = [*up, render(alone.strands, bust, View(), rc)]
        pics += [render(h, bust, v, rc) for h in (built.strands, true) for v in (View(), side)]
        labels = [f"{fam}: sketch", "S2ONet map", "network alone", "built, front", "built, side"]
        labels += ["true, front", "true, side"]
        rows.append(side_by_side(pics, labels))
    save_png(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
