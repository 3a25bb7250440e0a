"""The app's responsiveness and the first build: idle CPU, orbit frame rate, build and update in the
window against a plain process, the GL backdrop, first builds and the whole-process CLI build.

    .venv/bin/python benchmarks/bench_app.py [--part all|app|first] [--roots 10000] [--idle 5]

``app`` runs the window in-process under a private Xvfb (apt-get install
xvfb), on the sample two-view sketches (samples/sessions/two_view.hairsession):
the idle CPU share (process CPU time over wall time while nothing happens),
the first build and the update made in the window (worker time, and wall
time until the hair is shown), the same two calls in a plain ``Session`` in
the same process, the GL sketch backdrop of the built hair, and the frame
time while orbiting it (level of detail on, then off). ``first`` runs fresh
processes: the first build with an empty bust-table cache and with a warm
one, and ``hairsketch build`` as a whole process, both ways.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SESSION = ROOT / "samples/sessions/two_view.hairsession"
SKETCH = ROOT / "samples/sketches/front_bob.json"


def _table(title, rows):
    print(f"\n{title}")
    w = max(len(r[0]) for r in rows)
    for name, value in rows:
        print(f"  {name:<{w}}  {value}")


def _ops():
    from hairsketch.session.fileformat import load_session

    return load_session(SESSION)["operations"]


def _cpu_share(fn) -> tuple[float, float]:
    t, c = time.perf_counter(), time.process_time()
    fn()
    wall = time.perf_counter() - t
    return (time.process_time() - c) / wall, wall


def bench_app(roots: int, idle_s: float, runs: int = 3) -> None:
    from hairsketch.app import strand_panel
    from hairsketch.app.input_queue import Sample
    from hairsketch.app.xvfb import headless_app
    from hairsketch.core.frame import View
    from hairsketch.session.session import Session

    t = time.perf_counter()
    with headless_app(roots=roots) as app:
        opened = time.perf_counter() - t
        while app.worker.prefetching:
            app.run(max_seconds=0.1)
        prefetched = time.perf_counter() - t
        app.run(max_seconds=1.0)
        share, wall = _cpu_share(lambda: app.run(max_seconds=idle_s))
        rows = [
            ("window open (Xvfb start included)", f"{opened:.2f} s"),
            ("networks and tables loaded in the background", f"{prefetched:.2f} s after start"),
            ("idle CPU share (one core = 100%)", f"{100 * share:.1f}% over {wall:.1f} s"),
        ]
        rows.append(("idle frames drawn", f"{app.pacer.frames} (skipped {app.pacer.skipped} loop turns)"))

        ops = _ops()
        sketch_front, view_side, sketch_side = ops[0], ops[2], ops[3]

        def settle():
            """Draw until both panels show the current state (shaded hair, backdrop)."""
            panel = app.strand_panel
            app.run(max_seconds=0.3)
            while (
                panel.last_fast
                or panel.needs_draw
                or panel.shading
                or app.sketch_panel.deferred
                or app.sketch_panel.needs_poll
            ):
                app.run(max_seconds=0.02)
            app.run(max_seconds=0.3)

        def in_app(kind_ops):
            # as a user works: each step (turning the bust, sketching) is shown before the next, and the
            # click on Build comes when the window has settled (a view change redraws both panels: that
            # frame belongs to the turn, seconds before the click, not to the build)
            app.strand_panel.wait_shading()
            for op in kind_ops:
                app.session.record(op)
                app._refresh()
                settle()
            t, c = time.perf_counter(), time.process_time()
            app.input.push(Sample(t, 5.0, 5.0, 0))  # as the click on Build: input the window lingers on
            app.build()
            while app.worker.busy or app.worker.has_events or app.shown_at is None or app.shown_at[0] < t:
                before = len(app.messages)
                app.run(max_seconds=0.02)
                for kind, text in app.messages[before:]:
                    if kind == "error":
                        raise SystemExit(f"the build failed in the app: {text}")
            # "shown": the end of the window frame that took up the result and drew the new hair in
            # the strand view (App.shown_at), from the Build click; CPU: every thread of the process
            shown, cpu["app"] = app.shown_at[0] - t, app.shown_at[1] - c
            while app.sketch_panel.deferred or app.sketch_panel.needs_poll:
                app.run(max_seconds=0.02)
            at = app.backdrop_at
            lag["backdrop"].append(at[0] - app.shown_at[0] if at and at[0] > app.shown_at[0] else 0.0)
            panel = app.strand_panel
            while panel.last_fast or panel.needs_draw or panel.shading:  # then the full, shaded hair
                app.run(max_seconds=0.02)
            full = time.perf_counter() - t
            return shown, full

        cpu, lag = {}, {"backdrop": [], "view": []}
        first_shown, first_full = in_app([sketch_front])
        first_worker = app.worker_elapsed
        upd_shown, upd_full = in_app([view_side, sketch_side])
        upd_worker = app.worker_elapsed
        strands = app.session.state.strands

        params = {"roots": roots, "seed": 0}
        plain_build, plain_edit, plain_cpu = [], [], {"build": [], "edit": []}

        def plain():
            s = Session()
            s.record(sketch_front)
            t, c = time.perf_counter(), time.process_time()
            s.do("build", params)
            plain_build.append(time.perf_counter() - t)
            plain_cpu["build"].append(time.process_time() - c)
            s.record(view_side)
            s.record(sketch_side)
            t, c = time.perf_counter(), time.process_time()
            s.do("edit", params)
            plain_edit.append(time.perf_counter() - t)
            plain_cpu["edit"].append(time.process_time() - c)

        # the app's warm build and update and the plain calls alternate, back to back (the machine is
        # shared); medians of ``runs`` each, the plain calls once more at the end
        warm = {"build": [], "update": []}  # (worker, shown, full, cpu until shown) per run
        for _ in range(runs):
            plain()
            app.new()
            for name, kind_ops in (("build", [sketch_front]), ("update", [view_side, sketch_side])):
                shown, full = in_app(kind_ops)
                warm[name].append((app.worker_elapsed, shown, full, cpu["app"]))
        plain()
        med = {k: [statistics.median(r[i] for r in v) for i in range(4)] for k, v in warm.items()}
        best = {k: [min(r[i] for r in v) for i in range(4)] for k, v in warm.items()}
        pb, pe = statistics.median(plain_build), statistics.median(plain_edit)
        cb, ce = statistics.median(plain_cpu["build"]), statistics.median(plain_cpu["edit"])

        def times(worker, shown, full, *_):
            return f"{worker:.2f} s worker, {shown:.2f} s shown, {full:.2f} s full frame"

        rows += [
            (f"first build in the app ({roots} roots)", times(first_worker, first_shown, first_full)),
            ("first update in the app", times(upd_worker, upd_shown, upd_full)),
            (f"build, plain process (warm, median of {runs + 1})", f"{pb:.2f} s, CPU {cb:.2f} s"),
            (f"update, plain process (warm, median of {runs + 1})", f"{pe:.2f} s, CPU {ce:.2f} s"),
            (f"build in the app again (warm, median of {runs})", times(*med["build"])),
            (f"update in the app again (warm, median of {runs})", times(*med["update"])),
        ]
        plain_best = {
            "build": (min(plain_build), min(plain_cpu["build"])),
            "update": (min(plain_edit), min(plain_cpu["edit"])),
        }
        for name, plain_s, plain_c in (("build", pb, cb), ("update", pe, ce)):
            worker, shown, full, used = med[name]
            bw, bs, bf, bc = best[name]
            ps, pc = plain_best[name]
            rows += [
                (
                    f"app / plain, {name} (worker, shown, full)",
                    f"{worker / plain_s:.2f}x, {shown / plain_s:.2f}x, {full / plain_s:.2f}x",
                ),
                (
                    f"process CPU until shown, app / plain: {name}",
                    f"{used:.2f} s / {plain_c:.2f} s = {used / plain_c:.2f}x",
                ),
                (
                    f"  best runs, app / plain: {name} (worker, shown; CPU)",
                    f"{bw / ps:.2f}x, {bs / ps:.2f}x; {bc / pc:.2f}x",
                ),
            ]

        for yaw in (30.0, 60.0, 0.0):  # a view change in the window: its backdrop in the same frame
            t = time.perf_counter()
            app.set_view(View(yaw))
            app.frame()
            lag["view"].append(time.perf_counter() - t)
        rows += [
            (
                "sketch backdrop after the strand view shows new hair",
                f"median {statistics.median(lag['backdrop']):.3f} s, max {max(lag['backdrop']):.3f} s",
            ),
            (
                "sketch backdrop after a view change (its frame)",
                f"median {statistics.median(lag['view']):.3f} s, max {max(lag['view']):.3f} s",
            ),
        ]
        gl = app.sketch_panel.gl
        times = []
        for yaw in (0.0, 30.0, 60.0, 90.0):
            t = time.perf_counter()
            gl.picture(View(yaw), strands)
            times.append(time.perf_counter() - t)
        rows.append(
            (f"sketch backdrop, GL ({len(strands)} strands)", f"{statistics.median(times):.3f} s median")
        )

        panel = app.strand_panel
        w, h = panel.size

        def orbit(n=12):
            panel.control.press(0, w / 2, h / 2)
            panel.frame_ms = max(panel.frame_ms, strand_panel.SLOW_FRAME_MS + 1)  # as after a slow frame
            ts, view, cpu = [], [], []
            for i in range(n):
                panel.control.drag(w / 2 + 10 * (i + 1), h / 2, h)
                panel._dirty = True
                t, c = time.perf_counter(), time.process_time()
                app.frame()
                ts.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
                view.append(panel.fast_ms / 1000 if panel.last_fast else panel.frame_ms / 1000)
            panel.control.release()
            app.run(max_seconds=0.5)
            return statistics.median(ts[2:]), statistics.median(view[2:]), statistics.median(cpu[2:])

        def orbit_during_update():
            """Orbit while an update runs, the drag's button held (the worker keeps a core free)."""
            from hairsketch.app.input_queue import LEFT

            app.input.push(Sample(time.perf_counter(), 5.0, 5.0, LEFT))
            app.build()
            panel.control.press(0, w / 2, h / 2)
            panel.frame_ms = max(panel.frame_ms, strand_panel.SLOW_FRAME_MS + 1)
            ts, i = [], 0
            while app.worker.busy:
                i += 1
                panel.control.drag(w / 2 + 10 * (i % 40), h / 2, h)
                panel._dirty = True
                t = time.perf_counter()
                app.frame()
                ts.append(time.perf_counter() - t)
            panel.control.release()
            app.input.push(Sample(time.perf_counter(), 5.0, 5.0, 0))
            while app.worker.has_events or panel.last_fast or panel.needs_draw:
                app.run(max_seconds=0.02)
            return statistics.median(ts), len(ts), app.worker_elapsed

        busy_frame, busy_n, busy_worker = orbit_during_update()
        lod, lod_view, lod_cpu = orbit()
        step, vstep = panel.renderer.lod_step, panel.renderer.lod_vstep
        old = strand_panel.SLOW_FRAME_MS
        strand_panel.SLOW_FRAME_MS = float("inf")  # never LOD: every frame the full hair
        full, _, _ = orbit()
        strand_panel.SLOW_FRAME_MS = old
        rows += [
            (
                f"orbit frame, LOD every {step}th strand, {vstep}th vertex, 1/{strand_panel.FAST_SCALE} size",
                f"{1000 * lod:.0f} ms = {1 / lod:.1f} fps (whole window)",
            ),
            (
                "  of which the strand view (render, read, upload)",
                f"{1000 * lod_view:.0f} ms; process CPU per frame {1000 * lod_cpu:.0f} ms",
            ),
            (
                f"orbit frame, full hair ({panel.renderer.samples}x MSAA)",
                f"{1000 * full:.0f} ms = {1 / full:.1f} fps (whole window)",
            ),
            ("strand view size", f"{w} x {h}, {panel.renderer.samples}x MSAA when still"),
            (
                "orbit frame during an update (LOD, the drag's button held)",
                f"{1000 * busy_frame:.0f} ms = {1 / busy_frame:.1f} fps over {busy_n} frames;"
                f" the update {busy_worker:.2f} s on the worker ({busy_worker / pe:.2f}x plain)",
            ),
        ]
    _table(f"the app under Xvfb ({os.cpu_count()} cores)", rows)


FIRST = """
import time
t0 = time.perf_counter()
from hairsketch.core.sketch import Sketch
from hairsketch.session.session import Session
s = Session()
s.do("sketch", {{"sketch": Sketch.load({sketch!r}).to_dict()}})
t1 = time.perf_counter()
s.do("build", {{"roots": {roots}, "seed": 0}})
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def run_process(cmd, cache: Path) -> tuple[float, str]:
    """Wall seconds and stdout of ``cmd`` run from the repo with ``cache`` as its cache folder and
    the default inference backend (also used by bench_cli.py)."""
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), PYTHONPATH=str(ROOT))
    env.pop("HAIRSKETCH_CACHE_DIR", None)
    env.pop("HAIRSKETCH_BACKEND", None)
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    if r.returncode:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed: {r.stderr[-2000:]}")
    return time.perf_counter() - t, r.stdout


def bench_first(roots: int) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("empty cache", "warm cache"):
            wall, out = run_process(
                [sys.executable, "-c", FIRST.format(sketch=str(SKETCH), roots=roots)], Path(tmp)
            )
            imp, build = (float(v) for v in out.split())
            rows.append(
                (
                    f"first build in a process, {name}",
                    f"{build:.2f} s (imports {imp:.2f} s, process {wall:.2f} s)",
                )
            )
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("empty cache", "warm cache"):
            out = Path(tmp) / "hair.obj"
            cmd = [
                sys.executable,
                "-m",
                "hairsketch",
                "build",
                str(SKETCH),
                "-o",
                str(out),
                "--roots",
                str(roots),
            ]
            wall, _ = run_process(cmd, Path(tmp))
            rows.append((f"hairsketch build, whole process, {name}", f"{wall:.2f} s"))
    # what a whole process cannot avoid: the interpreter and the imports a build needs (best of 3 each)
    imports = ("pass", "import numpy", "import scipy.ndimage", "import torch", "import hairsketch.pipeline")
    for code in imports:
        wall = min(
            run_process([sys.executable, "-c", code], Path(tempfile.gettempdir()))[0] for _ in range(3)
        )
        rows.append((f"python -c '{code}' (best of 3)", f"{wall:.2f} s"))
    _table(f"first builds ({roots} roots, {SKETCH.name}, {os.cpu_count()} cores)", rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("all", "app", "first"), default="all")
    parser.add_argument("--roots", type=int, default=10000)
    parser.add_argument("--idle", type=float, default=5.0, help="seconds of idle measured")
    parser.add_argument("--runs", type=int, default=3, help="warm builds and updates in the app (median)")
    args = parser.parse_args()
    if args.part in ("all", "first"):
        bench_first(args.roots)
    if args.part in ("all", "app"):
        bench_app(args.roots, args.idle, max(1, args.runs))


if __name__ == "__main__":
    main()
