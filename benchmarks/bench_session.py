"""Session figures: sample files (size, load, save, replay), undo/redo latency, memory of 50 steps.

    .venv/bin/python benchmarks/bench_session.py [--runs 5]

The samples are samples/sessions/*.hairsession (made by the real pipeline).
The 50-step session alternates view, sketch and build operations (10
builds of 4,000 roots with the shipped networks); its memory is the growth
of the process's resident set and the bytes of recorded arrays.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from timing import run_times

from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch
from hairsketch.session.fileformat import load_session, save_session
from hairsketch.session.replay import replay
from hairsketch.session.session import Session

ROOT = Path(__file__).resolve().parents[1]


def _median(fn, runs):
    return statistics.median(run_times(fn, runs, warm=False).wall)


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 1e6


def _array_bytes(ops) -> int:
    def walk(x):
        if isinstance(x, np.ndarray):
            return x.nbytes
        if isinstance(x, dict):
            return sum(walk(v) for v in x.values())
        if isinstance(x, list):
            return sum(walk(v) for v in x)
        return 0

    return sum(walk(op["outputs"]) for op in ops)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    print("| sample | operations | size MB | load s | save s | replay --check s |\n|---|---|---|---|---|---|")
    tmp = Path(tempfile.mkdtemp())
    for f in sorted((ROOT / "samples" / "sessions").glob("*.hairsession")):
        doc = load_session(f)
        load = _median(lambda f=f: load_session(f), args.runs)
        save = _median(lambda doc=doc: save_session(tmp / "x.hairsession", doc), args.runs)
        t = time.perf_counter()
        reports, _, _ = replay(doc, check=True)
        rep = time.perf_counter() - t
        assert all(r.ok for r in reports), f.name
        n = len(doc["operations"])
        print(f"| {f.name} | {n} | {f.stat().st_size / 1e6:.1f} | {load:.3f} | {save:.3f} | {rep:.2f} |")

    sketches = [Sketch.load(p) for p in sorted((ROOT / "samples" / "sketches").glob("*.json"))]
    rss0 = _rss_mb()
    s = Session()
    t_build = []
    for k in range(50):
        if k % 5 == 4:
            t = time.perf_counter()
            s.do("build", {"roots": 4000})
            t_build.append(time.perf_counter() - t)
        elif k % 5 == 0:
            s.do("view", View(10.0 * (k % 3), 0, 0).to_dict())
        else:
            sk = sketches[k % len(sketches)]
            s.do("sketch", {"sketch": Sketch(sk.image_size, View(), sk.mask, sk.strokes).to_dict()})
    rss = _rss_mb() - rss0
    undo = []
    redo = []
    for _ in range(50):
        t = time.perf_counter()
        s.undo()
        undo.append(time.perf_counter() - t)
    for _ in range(50):
        t = time.perf_counter()
        s.redo()
        redo.append(time.perf_counter() - t)
    arrays = _array_bytes(s.operations) / 1e6
    print(
        f"\n50-step session (10 builds, median build {statistics.median(t_build):.2f} s): "
        f"recorded arrays {arrays:.0f} MB, resident set grew {rss:.0f} MB; "
        f"undo median {statistics.median(undo) * 1e6:.1f} µs (max {max(undo) * 1e6:.1f}), "
        f"redo median {statistics.median(redo) * 1e6:.1f} µs (max {max(redo) * 1e6:.1f})"
    )


if __name__ == "__main__":
    main()
