"""Timings of the all-views evaluation of one sample (``eval pipeline --all-views``), build excluded.

    .venv/bin/python benchmarks/bench_all_views.py [--data /work/data/v2] [--runs 3] [--samples 2]

For the first ``--samples`` samples of the test split, after a warm-up, the
median of ``--runs`` runs of: the true strands' three views (once per style
in the evaluation), the scoring of the build against them
(:func:`~hairsketch.eval.all_views.score_build`), and its parts. One thread
(``OMP_NUM_THREADS=1`` is set here). Prints one markdown table.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402

from timing import run_times  # noqa: E402

from hairsketch.core.bust import Bust  # noqa: E402
from hairsketch.core.frame import View  # noqa: E402
from hairsketch.dataset.reader import Dataset  # noqa: E402
from hairsketch.eval.all_views import VIEWS, curvature_ratio, render_views, score_build  # noqa: E402
from hairsketch.pipeline import build_from_maps  # noqa: E402
from hairsketch.strands.styles import generate_style  # noqa: E402


def _median(fn, runs: int) -> float:
    return statistics.median(run_times(fn, runs).wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="/work/data/v2")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--samples", type=int, default=2)
    args = parser.parse_args()
    ds = Dataset(args.data, "test")
    bust = Bust.default()
    cfg = ds.manifest["config"]
    print("| sample | strands built / true | true views (s) | score_build (s) | built views | curvature |")
    print("|---|---|---|---|---|---|")
    for i in range(args.samples):
        s = ds[i]
        rec = s["record"]
        view = View.from_dict(rec["view"])
        built = build_from_maps(s["sketch"], s["sketch_mask"], view, bust)
        true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
        tv = render_views(true, bust)
        t_true = _median(lambda: render_views(true, bust), args.runs)  # noqa: B023
        t_score = _median(lambda: score_build(built, true, bust, tv), args.runs)  # noqa: B023
        t_views = _median(lambda: render_views(built.strands, bust, VIEWS), args.runs)  # noqa: B023
        t_curv = _median(lambda: curvature_ratio(built.strands, true), args.runs)  # noqa: B023
        print(
            f"| {i} {rec['family']} ({rec['sketch_kind']}, yaw {view.yaw:.0f}) | {len(built.strands)} / "
            f"{len(true)} | {t_true:.2f} | **{t_score:.2f}** | {t_views:.2f} | {t_curv:.2f} |"
        )


if __name__ == "__main__":
    main()
