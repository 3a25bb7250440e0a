"""Orbit frames of the app's strand view, whole window, wall and process CPU: comparable across trees.

    PYTHONPATH=<tree> .venv/bin/python benchmarks/bench_app_orbit.py [--reps 3] [--frames 10]

Builds the sample's front sketch (samples/sessions/two_view.hairsession,
10,000 roots) in a plain session, shows it in the window under a private
Xvfb, then drags the camera as after a slow frame (the level of detail on)
and times each whole window frame (``App.frame``): wall time and the
process's CPU time (every thread: llvmpipe's included). It uses only what
the app had before the fast-frame work (a tree from before it runs it too:
``git archive 847c82e | tar -x -C /tmp/old``), so two trees can be measured
back to back on a shared machine, where CPU per frame is the steadier figure.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import hairsketch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--frames", type=int, default=10)
    args = parser.parse_args()
    from hairsketch.app import strand_panel
    from hairsketch.app.xvfb import headless_app
    from hairsketch.session.fileformat import load_session

    tree = Path(hairsketch.__file__).resolve().parents[1]
    ops = load_session(tree / "samples/sessions/two_view.hairsession")["operations"]
    rows = []
    with headless_app(roots=10000, prefetch=False) as app:
        app.session.record(ops[0])
        app.session.do("build", {"roots": 10000, "seed": 0})
        app._refresh()
        app.run(max_seconds=0.5)
        app.strand_panel.wait_shading()
        app.run(max_seconds=0.5)
        panel = app.strand_panel
        w, h = panel.size
        for rep in range(args.reps):
            panel.control.press(0, w / 2, h / 2)
            panel.frame_ms = max(panel.frame_ms, strand_panel.SLOW_FRAME_MS + 1)  # as after a slow frame
            walls, cpus = [], []
            for i in range(args.frames):
                panel.control.drag(w / 2 + 10 * (i + 1), h / 2, h)
                panel._dirty = True
                t, c = time.perf_counter(), time.process_time()
                app.frame()
                walls.append(time.perf_counter() - t)
                cpus.append(time.process_time() - c)
            panel.control.release()
            app.run(max_seconds=0.3)
            wall, cpu = statistics.median(walls[2:]), statistics.median(cpus[2:])
            rows.append((rep + 1, wall, cpu, os.getloadavg()[0]))
    print(f"\norbit frames, {tree} ({len(app.session.state.strands)} strands, view {w} x {h})")
    print("| run | wall ms | fps | process CPU ms | load average |")
    print("|---|---|---|---|---|")
    for rep, wall, cpu, load in rows:
        print(f"| {rep} | {1000 * wall:.0f} | {1 / wall:.1f} | {1000 * cpu:.0f} | {load:.1f} |")


if __name__ == "__main__":
    main()
