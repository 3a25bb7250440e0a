"""Read and write times of the strand file formats, and the bust's kernels.

.venv/bin/python benchmarks/bench_io.py [--strands 10000] [--vertices 100] [--runs 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from timing import run_times

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.strands.io import load_strands, save_strands
from hairsketch.strands.styles import generate_style


def _time(fn, runs: int) -> float:
    return statistics.median(run_times(fn, runs).wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strands", type=int, default=10_000)
    parser.add_argument("--vertices", type=int, default=100)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    strands = generate_style("long_straight", 0, args.strands, args.vertices)[0]
    bust = Bust.default()
    pts = np.random.default_rng(0).uniform(bust.vertices.min(0), bust.vertices.max(0), (1_000_000, 3))
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for ext in (".data", ".hair", ".obj"):
            p = Path(d) / f"h{ext}"
            runs = args.runs if ext != ".obj" else max(1, args.runs // 2)
            w = _time(lambda p=p: save_strands(p, strands), runs)
            r = _time(lambda p=p: load_strands(p), runs)
            rows.append((f"write {ext} ({p.stat().st_size / 1e6:.1f} MB)", w))
            rows.append((f"read {ext}", r))
    rows += [
        ("bust sdf, 1e6 points", _time(lambda: bust.sdf(pts), args.runs)),
        (
            "bust scalp_roots(10000), new seed each run",
            _time(lambda: Bust.default().scalp_roots(10000, int(time.time_ns() % 10**6) + 99), 3),
        ),
        (
            "bust depth_map, 128 px, new view each run",
            _time(lambda: bust.depth_map(View(float(time.time_ns() % 360))), args.runs),
        ),
        (
            "generate_style('long_straight'), 10k x 100",
            _time(lambda: generate_style("long_straight", 1, args.strands, args.vertices), 3),
        ),
    ]
    print(f"data: {strands.n_strands:,} strands, {strands.n_points:,} vertices")
    print("| operation | median s |")
    print("|---|---|")
    for name, t in rows:
        print(f"| {name} | {t:.4f} |")


if __name__ == "__main__":
    main()
