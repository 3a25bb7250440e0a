"""Whole-process ``hairsketch build`` with the numpy and the torch backend, and the networks' forward times.

    .venv/bin/python benchmarks/bench_cli.py [--runs 5] [--roots 10000]

Table 1: ``python -m hairsketch build samples/sketches/front_bob.json -o out.obj --backend B``
as a whole process (wall clock of the subprocess, warm bust cache: one unmeasured run
first), best, median and worst of ``--runs`` per backend, the runs of the two
backends interleaved; with the median of each stage the CLI reports, the rest of its
in-process time (rasterizing, the bust's tables, the OBJ write), and the interpreter's
floor (``python -c pass``, ``import numpy``, ``import hairsketch.pipeline``). Table 2:
S2ONet and O2VNet (the shipped weights, on that sketch's real inputs) in numpy and in
torch in this process: the first call and the best and median of ``--runs`` after it.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench_app import SKETCH, run_process  # the benchmarks folder is the script's path

BACKENDS = ("numpy", "torch")


def _stages(out: str) -> dict[str, float]:
    """The CLI's ``N strands in T s (load a s, s2o b s, ...)`` line as {stage: seconds}, with
    ``in-process`` = T and ``rest`` = T minus the stages (rasterizing, ``Bust.default()``, the write)."""
    m = re.search(r"strands in ([\d.]+) s \((.*)\)", out)
    if not m:
        raise SystemExit(f"no timing line in the build's output: {out[-500:]}")
    stages = {k: float(v) for k, v in re.findall(r"(\w+) ([\d.]+) s", m.group(2))}
    total = float(m.group(1))
    return {**stages, "rest": total - sum(stages.values()), "in-process": total}


def _fmt(values: list[float]) -> str:
    return f"{min(values):.2f} / {statistics.median(values):.2f} / {max(values):.2f}"


def bench_process(runs: int, roots: int) -> None:
    walls: dict[str, list[float]] = {b: [] for b in BACKENDS}
    stages: dict[str, list[dict[str, float]]] = {b: [] for b in BACKENDS}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "hair.obj"

        def cmd(b: str) -> list[str]:
            return [sys.executable, "-m", "hairsketch", "build", str(SKETCH), "-o", str(out),
                    "--roots", str(roots), "--backend", b]  # fmt: skip

        run_process(cmd("numpy"), Path(tmp))  # fills the bust cache
        for _ in range(runs):
            for b in BACKENDS:
                wall, text = run_process(cmd(b), Path(tmp))
                walls[b].append(wall)
                stages[b].append(_stages(text))
        floors = {
            code: [run_process([sys.executable, "-c", code], Path(tmp))[0] for _ in range(runs)]
            for code in ("pass", "import numpy", "import hairsketch.pipeline", "import torch")
        }
    print(f"\nwhole-process `hairsketch build` ({SKETCH.name}, {roots} roots, warm bust cache, "
          f"{os.cpu_count()} cores), seconds, best / median / worst of {runs}\n")  # fmt: skip
    print("| | " + " | ".join(f"--backend {b}" for b in BACKENDS) + " |")
    print("|---|" + "---|" * len(BACKENDS))
    print("| whole process | " + " | ".join(_fmt(walls[b]) for b in BACKENDS) + " |")
    for key in stages["numpy"][0]:
        cells = [f"{statistics.median(s[key] for s in stages[b]):.2f}" for b in BACKENDS]
        print(f"| {key} (median) | " + " | ".join(cells) + " |")
    for b in BACKENDS:  # what the in-process figure leaves out: interpreter, imports, exit
        rest = [w - s["in-process"] for w, s in zip(walls[b], stages[b], strict=True)]
        walls[b] = rest
    print("| outside the build (start, imports, exit; median) | "
          + " | ".join(f"{statistics.median(walls[b]):.2f}" for b in BACKENDS) + " |")  # fmt: skip
    for code, values in floors.items():
        print(f"| `python -c '{code}'` | {_fmt(values)} | |")


def bench_forward(runs: int) -> None:
    import numpy as np

    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import FULL, IMAGE_SIZE
    from hairsketch.core.sketch import Sketch
    from hairsketch.models.inference import _run as run_net
    from hairsketch.models.inference import load_generator, s2o_input

    sketch = Sketch.load(SKETCH)
    sketch_map, mask = sketch.rasterize(IMAGE_SIZE)
    depth = Bust.default().depth_map(sketch.view, IMAGE_SIZE, FULL)
    rows = []
    for name in ("s2o", "o2v"):
        cells = []
        for b in BACKENDS:
            t = time.perf_counter()
            net = load_generator(name, backend=b)
            load = time.perf_counter() - t
            if name == "s2o":
                x = (s2o_input(net, sketch_map, mask),)
            else:
                s2o = load_generator("s2o", backend=b)
                x = (np.concatenate([run_net(s2o, s2o_input(s2o, sketch_map, mask)), depth[None]]),)
            times = []
            for _ in range(runs + 1):
                t = time.perf_counter()
                run_net(net, *x)
                times.append(time.perf_counter() - t)
            cells.append(
                f"{load:.3f} | {times[0]:.3f} | {min(times[1:]):.3f} / {statistics.median(times[1:]):.3f}"
            )
        rows.append((name, cells))
    print(f"\nforward passes in this process (shipped weights, {SKETCH.name}'s inputs), seconds; "
          f"load, first call, best / median of {runs} after it\n")  # fmt: skip
    print("| network | numpy load | numpy first | numpy best / median | torch load | torch first | "
          "torch best / median |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name, cells in rows:
        print(f"| {name} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--roots", type=int, default=10000)
    parser.add_argument("--part", choices=("all", "process", "forward"), default="all")
    args = parser.parse_args()
    if args.part in ("all", "process"):
        bench_process(args.runs, args.roots)
    if args.part in ("all", "forward"):
        bench_forward(args.runs)


if __name__ == "__main__":
    main()
