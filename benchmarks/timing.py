"""What the benchmark scripts share: timing a call over several runs (``import timing`` from a
script in this folder)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

__all__ = ["Runs", "run_times"]


@dataclass
class Runs:
    """Seconds per run: ``wall``, and ``cpu`` (this process) when asked; ``out``: the last result."""

    wall: list = field(default_factory=list)
    cpu: list = field(default_factory=list)
    out: object = None


def run_times(fn, runs: int, warm: bool = True) -> Runs:
    """``fn()`` ``runs`` times, after one warm-up call unless ``warm`` is False."""
    r = Runs()
    if warm:
        r.out = fn()
    for _ in range(runs):
        t, c = time.perf_counter(), time.process_time()
        r.out = fn()
        r.wall.append(time.perf_counter() - t)
        r.cpu.append(time.process_time() - c)
    return r
