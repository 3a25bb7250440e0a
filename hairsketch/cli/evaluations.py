"""``hairsketch eval TARGET``: the evaluations that print a table."""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from hairsketch.cli.registry import command, registrar

#: ``hairsketch eval TARGET``: name -> (help, fn(args), configure(parser)).
_EVAL_TARGETS: dict[str, tuple[str, Callable, Callable]] = {}


eval_target = registrar(_EVAL_TARGETS, "``hairsketch eval NAME``")


def _configure_eval(p):
    sub = p.add_subparsers(dest="target", metavar="TARGET", title="targets", required=True)
    for name, (help, fn, configure) in _EVAL_TARGETS.items():
        t = sub.add_parser(name, help=help, description=help)
        configure(t)
        t.set_defaults(eval_func=fn)


@command("eval", "evaluations that print a table (targets: growth, models, pipeline)", _configure_eval)
def _eval(args):
    args.eval_func(args)


def _configure_eval_growth(p):
    p.add_argument("--styles", type=int, default=20, help="held-out procedural styles (default 20)")
    p.add_argument("--seed", type=int, default=0, help="which held-out styles; the growth seed (default 0)")
    p.add_argument(
        "--strands", type=int, default=10000, help="strands per style, roots grown (default 10000)"
    )
    p.add_argument("--vertices", type=int, default=100, help="vertices per true strand (default 100)")
    p.add_argument("--scale", choices=["full", "half"], default="full", help="volume resolution")
    p.add_argument("--quiet", action="store_true", help="no per-style lines")


_EVAL_GROWTH_HELP = "grow from the voxelized field of held-out styles; ours beside the simple grower"


@eval_target("growth", _EVAL_GROWTH_HELP, _configure_eval_growth)
def _eval_growth(args):
    from hairsketch.core.frame import box_for
    from hairsketch.eval.growth import evaluate_growth, format_table

    if args.styles < 1 or args.strands < 1 or args.vertices < 2:
        raise ValueError("--styles and --strands must be positive and --vertices at least 2")
    t0 = time.perf_counter()
    log = None if args.quiet else (lambda s: print(s, flush=True))
    ev = evaluate_growth(args.styles, args.seed, args.strands, args.vertices, box_for(args.scale), log=log)
    print(
        f"growth evaluation: {args.styles} held-out styles (seed {args.seed}), {args.strands} strands x "
        f"{args.vertices} vertices, {args.scale} volume, {time.perf_counter() - t0:.0f} s"
    )
    print(format_table(ev))


def _configure_eval_models(p):
    p.add_argument("--data", required=True, help="dataset folder with a test split")
    p.add_argument("--limit", type=int, help="use only the first N test samples")
    p.add_argument("--weights", default=None, help="folder of weights files (default: the shipped ones)")
    p.add_argument("--only", choices=["s2o", "o2v"], help="evaluate one network only")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


_ABLATIONS = {
    "s2o": [
        ("S2ONet, random selection (ii)", "s2o_random"),
        ("S2ONet", "s2o_v1"),
        ("S2ONet residual, v2", "s2o_v2"),
    ],
    "o2v": [
        ("HairGAN-style 2D only", "o2v_2d"),
        ("O2VNet without proj. & Lap.", "o2v_no_proj"),
        ("O2VNet", "o2v_full"),
        ("O2VNet without proj. & Lap., v2", "o2v_v2"),
    ],
}


def _weights_path(folder: str | None, name: str) -> str:
    from hairsketch.models.inference import WEIGHTS_DIR

    return os.path.join(folder or WEIGHTS_DIR, f"{name}.pt")


@eval_target(
    "models", "S2ONet and O2VNet against the paper's baselines on held-out styles", _configure_eval_models
)
def _eval_models(args):
    import torch

    from hairsketch.eval.models import evaluate_o2v, evaluate_s2o, format_models_table, inference_time
    from hairsketch.models.inference import load_generator

    torch.set_num_threads(2)
    nets = {
        kind: {label: load_generator(_weights_path(args.weights, name), "torch") for label, name in rows}
        for kind, rows in _ABLATIONS.items()
        if args.only in (None, kind)
    }
    times = {label: inference_time(m) for group in nets.values() for label, m in group.items()}
    s2o = evaluate_s2o(args.data, nets["s2o"], args.limit, args.quiet) if "s2o" in nets else None
    o2v = evaluate_o2v(args.data, nets["o2v"], args.limit, args.quiet) if "o2v" in nets else None
    print(format_models_table(s2o, o2v, times))


def _configure_eval_curl(p):
    p.add_argument("--data", required=True, help="dataset folder with a test split")
    p.add_argument("--styles", type=int, help="use only the first N test styles (one view each)")
    p.add_argument("--weights", default=None, help="folder of weights files (default: the shipped ones)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


@eval_target(
    "curl",
    "O2VNet's full objective against the ablation without projection and Laplacian terms: the curl of "
    "grown strands against the truth, per family",
    _configure_eval_curl,
)
def _eval_curl(args):
    from hairsketch.eval.curl import evaluate_curl, format_curl_table

    if args.styles is not None and args.styles < 1:
        raise ValueError(f"--styles must be at least 1, got {args.styles}")
    variants = {
        "full objective": _weights_path(args.weights, "o2v_full"),
        "without proj. & Lap.": _weights_path(args.weights, "o2v_no_proj"),
    }
    ev = evaluate_curl(args.data, variants, args.styles, quiet=args.quiet)
    print(f"O2VNet curl: {len(ev['rows'])} test styles of {args.data}, true maps in (the image path)\n")
    print(format_curl_table(ev))


def _configure_eval_v2v(p):
    p.add_argument("--data", required=True, help="pairs folder made by `data build-v2v`, with a test split")
    p.add_argument("--limit", type=int, help="use only the first N test pairs")
    p.add_argument("--weights", default=None, help="folder of weights files (default: the shipped ones)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


#: ``eval v2v`` rows: label -> weights name (the update networks; no update and from scratch need none).
_V2V_ROWS = [("Delanoy-style 2D update", "v2v_2d"), ("V2VNet", "v2v")]


@eval_target(
    "v2v",
    "V2VNet against no update, from scratch and the 2D-only update on held-out pairs",
    _configure_eval_v2v,
)
def _eval_v2v(args):
    import torch

    from hairsketch.eval.models import inference_time
    from hairsketch.eval.v2v import evaluate_v2v, format_v2v_table
    from hairsketch.models.inference import load_generator

    torch.set_num_threads(2)
    o2v = load_generator(_weights_path(args.weights, "o2v_no_proj"), "torch")
    nets = {label: load_generator(_weights_path(args.weights, name), "torch") for label, name in _V2V_ROWS}
    times = {"from scratch": inference_time(o2v), **{k: inference_time(m) for k, m in nets.items()}}
    ev = evaluate_v2v(args.data, nets, o2v, args.limit, args.quiet)
    print(format_v2v_table(ev, times))


def _configure_eval_pipeline(p):
    p.add_argument("--data", required=True, help="dataset folder with a test split")
    p.add_argument("--styles", type=int, default=20, help="held-out styles (default 20)")
    p.add_argument("--split", default="test", help="dataset split (default test; val to tune)")
    p.add_argument(
        "--no-contour", action="store_true", help="also score the networks' field alone, without the contour"
    )
    p.add_argument(
        "--all-views",
        action="store_true",
        help="every sample of the split built from its own sketch and view, scored from the front, side "
        "and back: bare scalp, see-through, hem steps, curvature, strokes, angle and IoU, per sketch kind "
        "and yaw bucket",
    )
    p.add_argument("--limit", type=int, help="--all-views: the first N samples of the split (default all)")
    p.add_argument("--json", metavar="PATH", help="--all-views: also write every sample's figures to PATH")
    p.add_argument("--s2o", default="s2o", help="--all-views: S2ONet weights, a name or a path (default s2o)")
    p.add_argument("--o2v", default="o2v", help="--all-views: O2VNet weights, a name or a path (default o2v)")
    p.add_argument(
        "--update",
        action="store_true",
        help="--all-views: score each view after a style's first as the multi-view Update of the build "
        "from the first view (V2VNet), beside that first build",
    )
    p.add_argument("--v2v", default="v2v", help="--update: V2VNet weights, a name or a path (default v2v)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


@eval_target(
    "pipeline", "sketch -> S2ONet -> O2VNet -> strands on held-out styles, rendered", _configure_eval_pipeline
)
def _eval_pipeline(args):
    from hairsketch.eval.pipeline import evaluate_pipeline, format_pipeline_table

    if args.all_views:
        return _eval_pipeline_all_views(args)
    if args.limit is not None or args.json or args.update:
        raise ValueError(
            "--limit, --json and --update go with --all-views (without it, --styles sets the count)"
        )
    if args.styles < 1:
        raise ValueError("--styles must be positive")
    ev = evaluate_pipeline(args.data, args.styles, quiet=args.quiet, split=args.split)
    print(format_pipeline_table(ev))
    if args.no_contour:
        ev = evaluate_pipeline(args.data, args.styles, quiet=args.quiet, contour=None, split=args.split)
        print("\n" + format_pipeline_table(ev))


def _finite_or_none(d: dict) -> dict:
    """``d`` with its NaN and infinite floats as None (JSON has no NaN)."""
    import math

    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in d.items()}


def _eval_pipeline_all_views(args):
    import json

    from hairsketch.eval.pipeline_views import evaluate_all_views, format_all_views_table, group_means
    from hairsketch.fileio import atomic_write, check_output

    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit must be positive, got {args.limit}")
    if args.json:
        check_output(args.json)
    ev = evaluate_all_views(
        args.data, args.limit, args.split, args.s2o, args.o2v, args.quiet, update=args.update, v2v=args.v2v
    )
    print(format_all_views_table(ev))
    if args.json:
        doc = {**ev, "groups": group_means(ev["rows"]), "s2o": args.s2o, "o2v": args.o2v, "v2v": args.v2v}
        doc["rows"] = [_finite_or_none(r) for r in doc["rows"]]
        doc["groups"] = {k: _finite_or_none(g) for k, g in doc["groups"].items()}
        atomic_write(args.json, (json.dumps(doc, indent=1) + "\n").encode())
        print(f"wrote {args.json}")


def _configure_eval_portrait(p):
    p.add_argument("--portraits", type=int, default=20, help="synthetic portraits (default 20)")
    p.add_argument("--seed", type=int, default=0, help="which held-out styles (default 0)")
    p.add_argument(
        "--strands", type=int, default=10000, help="strands per true style and grown (default 10000)"
    )
    p.add_argument("--quiet", action="store_true", help="no per-portrait lines")


@eval_target(
    "portrait",
    "synthetic portraits -> mask, orientation, image-path build, against the truth",
    _configure_eval_portrait,
)
def _eval_portrait(args):
    from hairsketch.eval.portrait import evaluate_portraits, format_portrait_table

    if args.portraits < 1:
        raise ValueError("--portraits must be positive")
    log = None if args.quiet else (lambda line: print(line, flush=True))
    ev = evaluate_portraits(args.portraits, args.seed, args.strands, args.strands, log)
    print(format_portrait_table(ev))
