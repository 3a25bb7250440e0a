"""Timings of the rasterizers and the field sampler on a synthetic head of hair.

    .venv/bin/python benchmarks/bench_raster.py [--strands 10000] [--vertices 100] [--runs 5]

Builds smooth wavy strands rooted on a sphere around the head centre and
falling downward (fixed seed), then times ``voxelize`` (full box),
``hair_maps`` (128 px) and ``sample_field`` (1e6 points), each the median of
``--runs`` runs after one warm-up, and prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics

import numpy as np
from timing import run_times

from hairsketch.core.field import FieldSampler, sample_field
from hairsketch.core.frame import FULL
from hairsketch.core.raster import hair_maps, voxelize
from hairsketch.core.strands import Strands

HEAD_CENTER = np.array([0.0, 1.75, 0.0])
HEAD_RADIUS = 0.11


def synthetic_strands(n_strands: int = 10_000, n_vertices: int = 100, seed: int = 0) -> Strands:
    """Wavy strands rooted on the upper part of a sphere, falling down (S x n vertices)."""
    rng = np.random.default_rng(seed)
    # roots: directions on the sphere with y above -0.2 (the scalp side)
    dirs = rng.normal(size=(n_strands * 2, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs = dirs[dirs[:, 1] > -0.2][:n_strands]
    roots = HEAD_CENTER + HEAD_RADIUS * dirs
    length = rng.uniform(0.2, 0.4, size=(n_strands, 1))
    s = np.linspace(0.0, 1.0, n_vertices)[None, :] * length  # (S, n) arc parameter
    # leave the scalp along the normal, then fall, with a small helix around the fall
    lift = 0.03 * (1.0 - np.exp(-s / 0.03))
    phase = rng.uniform(0, 2 * np.pi, size=(n_strands, 1))
    wave = 0.008 * np.stack([np.sin(s / 0.02 + phase), np.zeros_like(s), np.cos(s / 0.02 + phase)], -1)
    fall = np.stack([np.zeros_like(s), -0.9 * s, np.zeros_like(s)], -1)
    pts = roots[:, None, :] + dirs[:, None, :] * lift[..., None] + fall + wave
    return Strands.from_array(pts.astype(np.float32))


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _time(fn, runs: int) -> tuple[float, float]:
    r = run_times(fn, runs)
    return statistics.median(r.wall), min(r.wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strands", type=int, default=10_000)
    parser.add_argument("--vertices", type=int, default=100)
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument(
        "--style",
        default="long_wavy",
        help="procedural family to time on, or 'synthetic' for wavy test curves",
    )
    args = parser.parse_args()

    if args.style == "synthetic":
        strands = synthetic_strands(args.strands, args.vertices)
    else:
        from hairsketch.strands.styles import generate_style

        strands = generate_style(args.style, 0, args.strands, args.vertices)[0]
    field = voxelize(strands, FULL)
    rng = np.random.default_rng(1)
    # sample points: the strand vertices themselves (the growth access pattern), plus
    # uniform random points in the box (worst case for the cache)
    along = np.resize(strands.points, (args.points, 3))
    uniform = (FULL.lo + rng.random((args.points, 3)) * (FULL.hi - FULL.lo)).astype(np.float32)
    sampler = FieldSampler(field, FULL)

    rows = [
        (f"voxelize, full box ({strands.n_points:,} vertices)", lambda: voxelize(strands, FULL)),
        ("hair_maps, 128 px", lambda: hair_maps(strands, 128, FULL)),
        (f"sample_field, {args.points:,} points along strands", lambda: sample_field(field, along, FULL)),
        (f"sample_field, {args.points:,} uniform points", lambda: sample_field(field, uniform, FULL)),
        ("FieldSampler call (prepared), along strands", lambda: sampler(along)),
    ]
    print(
        f"machine: {platform.platform()}, {_cpu_model()}, "
        f"{os.cpu_count()} cpus, python {platform.python_version()}, numpy {np.__version__} "
        "(single-threaded numpy; torch is not used)"
    )
    print(
        f"data: {args.style}, {strands.n_strands:,} strands, {strands.n_points:,} vertices, "
        f"field {field.shape}"
    )
    print()
    print("| operation | median s | min s | runs |")
    print("|---|---|---|---|")
    for name, fn in rows:
        med, best = _time(fn, args.runs)
        print(f"| {name} | {med:.4f} | {best:.4f} | {args.runs} |")


if __name__ == "__main__":
    main()
