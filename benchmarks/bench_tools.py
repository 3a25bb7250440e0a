"""Timings of the seven editing tools on a full head of hair (the issue's speed targets).

    .venv/bin/python benchmarks/bench_tools.py [--strands 10000] [--vertices 100] [--runs 5]

Grows a procedural long wavy style (``generate_style('long_wavy', 0)``,
``--strands`` x ``--vertices``) and times each library call in the front
view's 512 x 512 sketch frame, the median of ``--runs`` runs after one
warm-up: a scissor cut across the hair (all layers, and front layer only),
a mask trim of the lower third (lasso form), the scalp selection of a region
and the strand-sketch selection of a traced strand, the deform of a
1,000-strand wisp (the factorization on press, then one solve per drag
update, over ``--runs`` drag targets), lengthen by 1.5 and shorten by 0.7
of every strand, a root-to-tip colour gradient and a scalp texture on
all hair, and a curl of all hair (6 mm ringlets, a turn per 25 mm; no target
was set: it is a one-shot Apply, like lengthen). Prints a markdown table with
the issue's targets: wall seconds, and the CPU seconds of this process (what
the call costs when the machine is shared).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.spatial import cKDTree
from timing import run_times

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.strands.styles import generate_style
from hairsketch.tools.cut import cut_strands
from hairsketch.tools.deform import WispDeform
from hairsketch.tools.project import project_points
from hairsketch.tools.select import select_by_stroke, select_on_scalp
from hairsketch.tools.trim import trim_by_lasso

SIZE = (512, 512)
VIEW = View()


def _median(fn, runs: int) -> tuple[float, float]:
    """Median wall and CPU (this process) seconds of ``runs`` calls after one warm-up."""
    r = run_times(fn, runs)
    return statistics.median(r.wall), statistics.median(r.cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strands", type=int, default=10000)
    parser.add_argument("--vertices", type=int, default=100)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--wisp", type=int, default=1000, help="strands in the deformed wisp")
    args = parser.parse_args()
    hair, _ = generate_style("long_wavy", 0, args.strands, args.vertices)
    Bust.default().front_z(VIEW, 128)  # the bust's z-buffer, cached as in the app
    xy, _ = project_points(hair.points, VIEW, SIZE)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    mid_y = 0.5 * (lo[1] + hi[1])
    stroke = np.array([[lo[0] - 5, mid_y], [0.5 * (lo[0] + hi[0]), mid_y + 10], [hi[0] + 5, mid_y]])
    cut_y = lo[1] + 0.66 * (hi[1] - lo[1])
    lasso = [[0, cut_y], [512, cut_y], [512, 512], [0, 512]]
    region = np.zeros(SIZE[::-1], dtype=bool)
    region[int(lo[1]) : int(lo[1]) + 120, 150:360] = True
    traced = xy[hair.offsets[123] : hair.offsets[124]]
    roots = hair.roots.astype(np.float64)
    wisp = np.zeros(len(hair), dtype=bool)
    front = int(np.argmax(roots[:, 2]))
    wisp[cKDTree(roots).query(roots[front], k=min(args.wisp, len(hair)))[1]] = True
    w_idx = np.flatnonzero(wisp)
    mids = hair.offsets[w_idx] + hair.counts[w_idx] // 2
    handle = project_points(hair.points[mids], VIEW, SIZE)[0].mean(axis=0)

    rows: list[tuple[str, tuple[float, float], str]] = []

    def row(name: str, fn, target: str) -> None:
        rows.append((name, _median(fn, args.runs), target))

    n_cut = cut_strands(hair, stroke, VIEW, SIZE).n_cut
    row(f"cut, all layers ({n_cut} strands cut)", lambda: cut_strands(hair, stroke, VIEW, SIZE), "<= 0.1")
    n_front = cut_strands(hair, stroke, VIEW, SIZE, front_only=True).n_cut
    row(
        f"cut, front layer only ({n_front} cut)",
        lambda: cut_strands(hair, stroke, VIEW, SIZE, front_only=True),
        "<= 0.1",
    )
    n_trim = trim_by_lasso(hair, lasso, VIEW, SIZE).n_cut
    row(f"trim, lasso form ({n_trim} strands cut)", lambda: trim_by_lasso(hair, lasso, VIEW, SIZE), "<= 0.1")
    n_scalp = int(select_on_scalp(hair, region, VIEW).sum())
    row(f"select on the scalp ({n_scalp} strands)", lambda: select_on_scalp(hair, region, VIEW), "<= 0.1")
    n_stroke = int(select_by_stroke(hair, traced, VIEW, SIZE).sum())
    row(
        f"select by a strand sketch ({n_stroke} strands)",
        lambda: select_by_stroke(hair, traced, VIEW, SIZE),
        "<= 0.1",
    )

    def press():
        return WispDeform(hair, wisp, VIEW, SIZE, handle, 60.0)

    row(f"deform: factorization on press ({wisp.sum()}-strand wisp)", press, "<= 0.3")
    d = press()
    targets = [handle + [20 * np.cos(a), 20 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, args.runs + 1)]
    solves, cpus = [], []
    for tgt in targets:
        t0, c0 = time.perf_counter(), time.process_time()
        d.solve(tgt)
        solves.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    rows.append(
        (
            "deform: one solve per drag update",
            (statistics.median(solves[1:]), statistics.median(cpus[1:])),
            "<= 0.05",
        )
    )
    try:
        from hairsketch.tools.lengthen import lengthen_strands

        row("lengthen x1.5, all strands", lambda: lengthen_strands(hair, 1.5), "<= 0.2")
        row("shorten x0.7, all strands", lambda: lengthen_strands(hair, 0.7), "<= 0.2")
    except ImportError:
        rows.append(("lengthen (tools/lengthen.py missing)", (float("nan"), float("nan")), "<= 0.2"))
    try:
        from hairsketch.tools.color import color_strands, texture_strands

        root, tip = (0.05, 0.03, 0.02), (0.6, 0.4, 0.2)
        row("colour, root-to-tip gradient, all", lambda: color_strands(hair, root, tip), "<= 0.2")
        tex = np.random.default_rng(0).random((256, 256, 3))
        row("texture from a 256 px image, all", lambda: texture_strands(hair, tex), "<= 0.2")
    except ImportError:
        rows.append(("colour (tools/color.py missing)", (float("nan"), float("nan")), "<= 0.2"))
    from hairsketch.tools.curl import curl_strands

    n_curled = curl_strands(hair, 0.006, 0.025).n_points
    row(f"curl all, 6 mm / 25 mm ({n_curled:,} vertices)", lambda: curl_strands(hair, 0.006, 0.025), "–")
    print(
        f"{len(hair):,} strands, {hair.n_points:,} vertices (long_wavy seed 0); median of {args.runs} runs\n"
    )
    print("| operation | median s | CPU s | target s |\n|---|---|---|---|")
    for name, (t, c), target in rows:
        print(f"| {name} | {t:.3f} | {c:.3f} | {target} |")


if __name__ == "__main__":
    main()
