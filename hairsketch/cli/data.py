"""``hairsketch data``: build, inspect and compare training datasets."""

from __future__ import annotations

import os
import time

from hairsketch.cli.registry import command


def _configure_data(p):
    sub = p.add_subparsers(dest="data_command", metavar="ACTION", required=True)
    b = sub.add_parser(
        "build",
        help="build (or resume) a training dataset, with a progress bar",
        description="Build (or resume) a training dataset. The default is dataset v2: the v2 family mix, "
        "views all round the head (yaw weighted front 0.5 / side 0.35 / back 0.15 among the random views), "
        "65%% hand-drawn-like sketches. --version 1 rebuilds the first dataset (yaw +-30, traced sketches).",
    )
    b.add_argument("--out", required=True, help="dataset folder (created; an existing build resumes)")
    b.add_argument(
        "--version", type=int, choices=[1, 2], default=2, help="dataset version and its defaults (default 2)"
    )
    b.add_argument("--styles", type=int, default=660, help="number of hairstyles (default 660)")
    b.add_argument("--views", type=int, default=4, help="views per style; view 0 is the front (default 4)")
    b.add_argument("--yaw", type=float, help="random views' yaw range, +- degrees (v2 180, v1 30)")
    b.add_argument("--pitch", type=float, default=15.0, help="pitch range, +- degrees (default 15)")
    b.add_argument("--roll", type=float, default=15.0, help="roll range, +- degrees (default 15)")
    b.add_argument(
        "--yaw-weights",
        metavar="F,S,B",
        help="shares of front (|yaw| < 45), side (45-135) and back (> 135) random views "
        "(v2 default 0.5,0.35,0.15); 'uniform' for yaw uniform in +-yaw",
    )
    b.add_argument(
        "--hand-share", type=float, help="share of views with a hand-drawn-like sketch (v2 0.65, v1 0)"
    )
    b.add_argument(
        "--scale", choices=["full", "half"], default="half", help="field resolution (default half)"
    )
    b.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    b.add_argument("--strands", type=int, default=10000, help="strands per procedural style (default 10000)")
    b.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes (default 2)")
    b.add_argument("--from-data", help="a folder of USC-HairSalon .data hairstyles to use instead")
    v = sub.add_parser(
        "build-v2v",
        help="build (or resume) V2VNet training pairs from a dataset (paper §4.2), with a progress bar",
    )
    v.add_argument("--source", required=True, help="a dataset folder made by `data build`")
    v.add_argument("--out", required=True, help="pairs folder (created; an existing build resumes)")
    v.add_argument("--o2v", default="o2v", help="O2VNet weights that make Y (default: the shipped o2v)")
    v.add_argument("--pairs", type=int, default=10, help="new views per training style (default 10)")
    v.add_argument("--eval-pairs", type=int, default=2, help="new views per val/test style (default 2)")
    v.add_argument("--train-styles", type=int, help="use only the first N training styles (default all)")
    v.add_argument("--eval-styles", type=int, help="use only the first N val and N test styles (default all)")
    v.add_argument("--yaw", type=float, default=135.0, help="new views' yaw range, +- degrees (default 135)")
    v.add_argument("--seed", type=int, default=0, help="seed of views and crops (default 0)")
    v.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes (default 2)")
    c = sub.add_parser(
        "compare",
        help="how alike two style collections are: nearest-style distances both ways, length, "
        "curliness and drape side by side",
        description="Compare two style collections. Each is gen:VERSION[:N[:SEED]] (the first N styles "
        "a dataset build of that version grows, default 51) or a folder of .data / .hair / .obj files.",
    )
    c.add_argument("a", help="collection A: gen:1, gen:2:60 or a folder of strand files")
    c.add_argument("b", help="collection B")
    c.add_argument("--png", help="write the histograms to this PNG")
    c.add_argument(
        "--strands", type=int, default=3000, help="strands grown per generated style (default 3000)"
    )
    c.add_argument("--per-style", type=int, default=300, help="strands compared per style (default 300)")
    s = sub.add_parser("stats", help="counts per family and split; strand length and occupancy histograms")
    s.add_argument("dir", help="dataset folder")
    w = sub.add_parser("show", help="draw one sample's maps to a PNG")
    w.add_argument("dir", help="dataset folder")
    w.add_argument("--index", type=int, default=0, help="sample index (default 0)")
    w.add_argument("-o", "--out", required=True, help="output PNG")


@command(
    "data",
    "training data: build a dataset, compare style collections, print statistics, show a sample",
    _configure_data,
)
def _data(args):
    from hairsketch.dataset.build import BuildConfig, build_dataset
    from hairsketch.dataset.reader import Dataset, dataset_stats, format_stats, sample_picture

    if args.data_command == "build":
        if args.styles < 1 or args.views < 1 or args.strands < 1 or args.workers < 1:
            raise ValueError("--styles, --views, --strands and --workers must be positive")
        config = BuildConfig.preset(
            args.version,
            styles=args.styles,
            scale=args.scale,
            seed=args.seed,
            n_strands=args.strands,
            from_data=args.from_data,
            sample=_sample_options(args),
        )
        t0 = time.perf_counter()
        m = build_dataset(args.out, config, workers=args.workers)
        print(
            f"{args.out}: {len(m['samples'])} samples, {m['style_splits']} styles per split, "
            f"{time.perf_counter() - t0:.0f} s"
        )
    elif args.data_command == "build-v2v":
        from hairsketch.dataset.v2v_pairs import V2VBuildConfig, build_v2v_pairs

        for name in ("pairs", "eval_pairs", "train_styles", "eval_styles", "workers"):
            value = getattr(args, name)
            if value is not None and value < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be positive, got {value}")
        config = V2VBuildConfig(
            source=args.source,
            o2v=args.o2v,
            pairs_per_style=args.pairs,
            eval_pairs_per_style=args.eval_pairs,
            train_styles=args.train_styles,
            eval_styles=args.eval_styles,
            yaw=args.yaw,
            seed=args.seed,
        )
        t0 = time.perf_counter()
        m = build_v2v_pairs(args.out, config, workers=args.workers)
        counts = {k: sum(1 for s in m["samples"] if s["split"] == k) for k in ("train", "val", "test")}
        print(f"{args.out}: {len(m['samples'])} pairs {counts}, {time.perf_counter() - t0:.0f} s")
    elif args.data_command == "compare":
        from hairsketch.dataset.compare import compare, compare_plot, format_compare, load_collection

        if args.strands < 1 or args.per_style < 1:
            raise ValueError("--strands and --per-style must be positive")
        a, b = (load_collection(x, args.per_style, args.strands, quiet=False) for x in (args.a, args.b))
        r = compare(a, b)
        print(format_compare(r))
        if args.png:
            compare_plot(r, args.png)
            print(f"wrote {args.png}")
    elif args.data_command == "stats":
        print(format_stats(dataset_stats(args.dir)))
    else:
        from hairsketch.core.images import save_png

        ds = Dataset(args.dir)
        if not 0 <= args.index < len(ds):
            raise ValueError(f"--index {args.index} is out of range: {args.dir} has {len(ds)} samples")
        save_png(args.out, sample_picture(ds[args.index]))
        print(f"{args.out}: sample {args.index} of {len(ds)}")


def _sample_options(args) -> dict:
    """The SampleConfig fields `data build` sets from its flags (the version's preset for the rest)."""
    out: dict = {"views": args.views, "pitch": args.pitch, "roll": args.roll}
    for name in ("pitch", "roll"):
        if not 0 <= out[name] <= 90:
            raise ValueError(f"--{name} must be between 0 and 90 degrees, got {out[name]:g}")
    if args.yaw is not None:
        if not 0 <= args.yaw <= 180:
            raise ValueError(f"--yaw must be between 0 and 180 degrees, got {args.yaw:g}")
        out["yaw"] = args.yaw
    if args.yaw_weights is not None:
        if args.yaw_weights.strip().lower() == "uniform":
            out["yaw_weights"] = None
        else:
            try:
                w = tuple(float(x) for x in args.yaw_weights.split(","))
            except ValueError:
                w = ()
            if len(w) != 3 or min(w) < 0 or sum(w) <= 0:
                raise ValueError(
                    f"--yaw-weights takes three non-negative shares F,S,B, got {args.yaw_weights!r}"
                )
            out["yaw_weights"] = w
    if args.hand_share is not None:
        if not 0 <= args.hand_share <= 1:
            raise ValueError(f"--hand-share must be between 0 and 1, got {args.hand_share:g}")
        out["hand_share"] = args.hand_share
    return out
