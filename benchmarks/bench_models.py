"""Inference time of the networks, batch 1, at every preset, and of the whole single-view build and update.

    .venv/bin/python benchmarks/bench_models.py [--runs 9] [--threads 2]

For S2ONet (the paper's and the residual variant), O2VNet, V2VNet (and the ablations) at the ``cpu`` and
``paper`` presets, with random weights (time does not depend on them), it
prints the median and minimum of ``--runs`` forward passes after one
warm-up, as one markdown table. With the shipped weights present it also
times ``build_single_view`` on samples/sketches/front_bob.json, per stage,
and (with V2VNet weights) ``update_view`` of that hair from a side sketch.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from hairsketch.eval.models import forward_times
from hairsketch.models.o2vnet import O2VConfig, O2VGenerator
from hairsketch.models.s2onet import S2OConfig, S2OGenerator
from hairsketch.models.v2vnet import Delanoy2DConfig, Delanoy2DGenerator, V2VConfig, V2VGenerator

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "sketches" / "front_bob.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(
        f"machine: {platform.platform()}, {os.cpu_count()} cpus, torch {torch.__version__}, "
        f"{torch.get_num_threads()} threads, batch 1"
    )
    nets = [
        ("S2ONet", "cpu", S2OGenerator(S2OConfig.cpu())),
        ("S2ONet", "paper", S2OGenerator(S2OConfig.paper())),
        ("S2ONet residual", "cpu (shipped)", S2OGenerator(S2OConfig.cpu().with_residual())),
        ("O2VNet", "cpu (shipped)", O2VGenerator(O2VConfig.cpu())),
        ("O2VNet", "paper", O2VGenerator(O2VConfig.paper())),
        ("HairGAN-style 2D only", "cpu", O2VGenerator(replace(O2VConfig.cpu(), unet=False))),
        ("V2VNet", "cpu (shipped)", V2VGenerator(V2VConfig.cpu())),
        ("V2VNet", "paper", V2VGenerator(V2VConfig.paper())),
        ("Delanoy-style 2D update", "cpu", Delanoy2DGenerator(Delanoy2DConfig.cpu())),
    ]
    print("\n| network | preset | output | parameters | median s | min s |\n|---|---|---|---|---|---|")
    for name, preset, net in nets:
        net.eval()
        t = forward_times(net, args.runs)
        c = net.config
        shape = (
            "2 x 128 x 128"
            if name.startswith("S2ONet")
            else f"3 x {c.depth} x {c.volume_size} x {c.volume_size}"
        )
        params = sum(p.numel() for p in net.parameters())
        med = statistics.median(t)
        print(f"| {name} | {preset} | {shape} | {params / 1e6:.2f} M | {med:.4f} | {min(t):.4f} |")

    from hairsketch.core.sketch import Sketch
    from hairsketch.models.inference import WEIGHTS_DIR
    from hairsketch.pipeline import build_single_view

    if not (WEIGHTS_DIR / "s2o_v2.pt").is_file() or not SAMPLE.is_file():
        print("\n(no shipped weights or sample sketch: pipeline not timed)")
        return
    sketch = Sketch.load(SAMPLE)
    from hairsketch.models.laplace import diffuse_strokes

    sketch_map, mask = sketch.rasterize(128)
    t = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        diffuse_strokes(sketch_map, mask)
        t.append(time.perf_counter() - t0)
    print(
        f"\nLaplacian diffusion of {SAMPLE.name}'s strokes (the residual S2ONet's input, part of its "
        f"stage below): median {statistics.median(t):.4f} s, min {min(t):.4f} s"
    )
    build_single_view(sketch)
    rows = [build_single_view(sketch).timings for _ in range(3)]
    print(f"\nsingle-view build of {SAMPLE.name}, 10,000 roots, median of 3 runs (s):\n")
    print("| stage | median s |\n|---|---|")
    for k in rows[0]:
        print(f"| {k} | {statistics.median(r[k] for r in rows):.3f} |")
    total = [sum(r.values()) for r in rows]
    print(f"| total | {statistics.median(total):.3f} |")
    if not (WEIGHTS_DIR / "v2v.pt").is_file():
        print("\n(no shipped V2VNet weights: update not timed)")
        return
    from hairsketch.core.frame import View
    from hairsketch.core.raster import hair_maps
    from hairsketch.eval.multiview import lengthened_sketch
    from hairsketch.pipeline import update_view

    hair = build_single_view(sketch).strands
    side = View(90.0)
    edit = lengthened_sketch(np.asarray(hair_maps(hair.rotated(side)).mask), side, 20)
    update_view(hair, edit)
    rows = [update_view(hair, edit).timings for _ in range(3)]
    print("\nmulti-view update of that hair from a side sketch (yaw 90), median of 3 runs (s):\n")
    print("| stage | median s |\n|---|---|")
    for k in rows[0]:
        print(f"| {k} | {statistics.median(r[k] for r in rows):.3f} |")
    print(f"| total | {statistics.median(sum(r.values()) for r in rows):.3f} |")


if __name__ == "__main__":
    main()
