"""docs/images/pipeline.png: hand-drawn-like sketches through the shipped networks, beside the true hair.

    .venv/bin/python benchmarks/figure_pipeline.py [--data data/v2] [-o docs/images/pipeline.png]

One row per yaw bucket of the sketch's view (front, side, back): the first
hand-drawn-like (``sketch_kind`` ``hand``) sample of the v2 test split in
that bucket, each of another family (a fixed rule, not a choice of good
cases). Each row: the sketch and its lasso, the S2ONet map, then the built
hair and the true hair from the front, the side and the back (CPU renderer).
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import orientation_to_rgb, save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.dataset.reader import Dataset
from hairsketch.dataset.samples import yaw_bucket
from hairsketch.pipeline import build_from_maps
from hairsketch.strands.styles import generate_style

VIEWS = {"front": View(), "side": View(90.0), "back": View(180.0)}


def pick(ds: Dataset) -> list[int]:
    """The first ``hand`` sample of each yaw bucket, families all different."""
    chosen: dict[str, int] = {}
    families: set[str] = set()
    for i, r in enumerate(ds.records):
        b = yaw_bucket(r["view"]["yaw"])
        if r.get("sketch_kind") == "hand" and b not in chosen and r["family"] not in families:
            chosen[b] = i
            families.add(r["family"])
    return [chosen[b] for b in VIEWS if b in chosen]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/v2")
    parser.add_argument("-o", "--out", default="docs/images/pipeline.png")
    args = parser.parse_args()
    ds = Dataset(args.data, "test")
    bust = Bust.default()
    cfg = ds.manifest["config"]
    rc = RenderConfig(size=256)
    rows = []
    for i in pick(ds):
        s = ds[i]
        rec = s["record"]
        view = View(**{k: float(rec["view"][k]) for k in ("yaw", "pitch", "roll")})
        built = build_from_maps(s["sketch"], s["sketch_mask"], view, bust)
        true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
        up = [
            np.kron(orientation_to_rgb(m, s["sketch_mask"]), np.ones((2, 2, 1), np.uint8))
            for m in (s["sketch"], built.orientation)
        ]
        pics = [*up, *(render(h, bust, v, rc) for h in (built.strands, true) for v in VIEWS.values())]
        name = f"{rec['family']}, yaw {view.yaw:.0f}"
        labels = [f"{name}: hand sketch", "S2ONet map"]
        labels += [f"built, {v}" for v in VIEWS] + [f"true, {v}" for v in VIEWS]
        rows.append(side_by_side(pics, labels))
        print(f"row: test sample {i} ({name}, {rec['sketch_kind']})")
    save_png(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
