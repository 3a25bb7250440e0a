"""The single-view build's time with issue 18's growth and contour fixes off and on.

    .venv/bin/python benchmarks/bench_build_views.py [--data /work/data/v2] [--styles 6] [--runs 3]

For the first ``--styles`` front-view samples of the dataset's val split (their
hand-drawn-like or traced sketch and its lasso), S2ONet runs once; then the
rest of the build (O2VNet, contour, growth) runs ``--runs`` times with each
setting, the two interleaved so that a busy machine slows both alike:

* before: ``GrowthConfig(scalp_reach=None, end_level=None)``,
  ``ContourConfig(trim_back=True, fill_depth=None)`` (the build before issue 18);
* after: the defaults (scalp fill, sub-voxel ends, the fill within the bust's
  profile, the front-layer trim beside the bust).

It prints one markdown table of median stage times and strand counts.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics

import numpy as np
import torch

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.dataset.reader import Dataset
from hairsketch.models.contour import ContourConfig
from hairsketch.pipeline import build_from_maps, build_from_orientation
from hairsketch.strands.growth import GrowthConfig

SETTINGS = {
    "before": (
        GrowthConfig(scalp_reach=None, end_level=None),
        ContourConfig(trim_back=True, fill_depth=None),
    ),
    "after": (GrowthConfig(), ContourConfig()),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="/work/data/v2")
    parser.add_argument("--styles", type=int, default=6)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(2)
    ds = Dataset(args.data, "val")
    bust = Bust.default()
    fronts = [i for i, r in enumerate(ds.records) if r["view_index"] == 0 and r["view"]["yaw"] == 0.0]
    times: dict[str, dict[str, list[float]]] = {k: {} for k in SETTINGS}
    counts: dict[str, list[int]] = {k: [] for k in SETTINGS}
    for i in fronts[: args.styles]:
        s = ds[i]
        first = build_from_maps(s["sketch"], s["sketch_mask"], View(), bust)  # warm-up and S2ONet
        for _ in range(args.runs):
            for name, (growth, contour) in SETTINGS.items():
                b = build_from_orientation(first.orientation, s["sketch_mask"], View(), bust, growth=growth,
                                           contour=contour)  # fmt: skip
                for k, v in b.timings.items():
                    times[name].setdefault(k, []).append(v)
                counts[name].append(len(b.strands))
    print(
        f"machine: {platform.platform()}, {os.cpu_count()} cpus, numpy {np.__version__}, torch 2 threads; "
        f"{args.styles} val styles x {args.runs} runs"
    )
    stages = ("o2v", "contour", "growth")
    print(
        "| setting | " + " | ".join(f"{k} (s)" for k in stages) + " | o2v + contour + growth (s) | strands |"
    )
    print("|---|" + "---:|" * (len(stages) + 2))
    for name in SETTINGS:
        med = {k: statistics.median(times[name][k]) for k in stages}
        total = statistics.median([sum(times[name][k][j] for k in stages) for j in range(len(counts[name]))])
        row = " | ".join(f"{med[k]:.3f}" for k in stages)
        print(f"| {name} | {row} | {total:.3f} | {np.mean(counts[name]):.0f} |")


if __name__ == "__main__":
    main()
