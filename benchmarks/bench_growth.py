"""Timings of strand growth (paper §4.3) against a plain per-strand Python reference.

    .venv/bin/python benchmarks/bench_growth.py [--roots 10000] [--runs 5] [--reference 200]

For each benchmark style (held-out procedural styles, 10,000 strands x 100
vertices, voxelized on the full 128 x 128 x 96 volume) it times, after one
warm-up, the median of ``--runs`` runs of: our grower with both passes, our
first pass alone, the simple grower, and the per-strand reference grower
(our first pass written one strand at a time in Python) on the first
``--reference`` roots, extrapolated linearly to all roots. It prints one
markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from dataclasses import replace

import numpy as np
from timing import run_times

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL
from hairsketch.core.raster import voxelize
from hairsketch.strands.growth import GrowthConfig, grow_strands
from hairsketch.strands.simple_grower import reference_grow, simple_grow_strands
from hairsketch.strands.styles import generate_style
from hairsketch.strands.styles.held_out import HELD_OUT_SEED

#: (family, seed offset): a long style (the worst case: long strands, many steps) and a bob.
STYLES = (("long_wavy", 7), ("bob", 3))


def _median(fn, runs: int) -> tuple[float, object]:
    r = run_times(fn, runs)
    return statistics.median(r.wall), r.out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--roots", type=int, default=10_000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--reference", type=int, default=200, help="roots the reference grows (extrapolated)")
    args = parser.parse_args()

    bust = Bust.default()
    config = GrowthConfig(n_roots=args.roots)
    first = replace(config, second_pass=None)
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cpus, numpy {np.__version__}, one thread"
    )
    print(f"config: {args.roots} roots, step {config.step} cell, volume {FULL.shape}, median of {args.runs}")
    print()
    print("| style | grower | strands | time (s) | vs ours, first pass | vs ours, both passes |")
    print("|---|---|---|---|---|---|")
    for family, k in STYLES:
        truth, _ = generate_style(family, HELD_OUT_SEED + k, 10_000, 100, bust)
        field = voxelize(truth, FULL)
        t_all, s_all = _median(lambda f=field: grow_strands(f, bust, config), args.runs)
        t_one, s_one = _median(lambda f=field: grow_strands(f, bust, first), args.runs)
        t_simple, s_simple = _median(lambda f=field: simple_grow_strands(f, bust, config), args.runs)
        t0 = time.perf_counter()
        ref = reference_grow(field, bust, first, limit=args.reference)
        t_ref = (time.perf_counter() - t0) * args.roots / args.reference
        name = f"{family} ({truth.lengths.mean() / FULL.cell:.0f} cells mean length)"
        rows = [
            ("ours, both passes", len(s_all), t_all),
            ("ours, first pass", len(s_one), t_one),
            ("simple grower", len(s_simple), t_simple),
            (
                f"per-strand Python reference, first pass ({args.reference} roots timed, "
                f"x{args.roots // args.reference})",
                round(len(ref) * args.roots / args.reference),
                t_ref,
            ),
        ]
        for grower, n, t in rows:
            print(f"| {name} | {grower} | {n:,} | {t:.3f} | {t / t_one:.1f}x | {t / t_all:.1f}x |")


if __name__ == "__main__":
    main()
