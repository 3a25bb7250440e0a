"""The ``hairsketch`` command. Each subcommand is a thin wrapper over library calls."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

__all__ = ["main"]

_COMMANDS: dict[str, tuple[str, Callable, Callable]] = {}


def command(name: str, help: str, configure: Callable = lambda parser: None):
    """Register ``fn(args)`` as a subcommand; ``configure(parser)`` adds its options."""

    def wrap(fn):
        _COMMANDS[name] = (help, fn, configure)
        return fn

    return wrap


def _view(text: str):
    from hairsketch.core.frame import View

    try:
        return View.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


#: Every strand file extension, for help texts (``hairsketch.strands.io.FORMATS``).
_HAIR_FORMATS = ".obj, .data (USC-HairSalon), .hair (cyHair), .abc (Alembic), .usd/.usda/.usdc"


def _load_hair(path: str, fit: bool = False):
    from hairsketch.cli_checks import warn_frame
    from hairsketch.strands.io import load_strands

    strands = load_strands(path)
    if fit:
        from hairsketch.strands.frame_check import fit_to_frame

        strands = fit_to_frame(strands)
    warn_frame(path, strands, fitted=fit)
    return strands


def _add_fit(p) -> None:
    p.add_argument(
        "--fit", action="store_true", help="align the strands to the bust by bounding box (another frame)"
    )


def _configure_render(p):
    p.add_argument("file", help=f"strands file: {_HAIR_FORMATS}")
    _add_fit(p)
    p.add_argument("--view", type=_view, default="0,0,0", help="yaw,pitch,roll in degrees (default 0,0,0)")
    p.add_argument("-o", "--out", required=True, help="output PNG")
    p.add_argument("--size", type=int, default=512, help="image side in pixels (default 512)")
    p.add_argument("--no-bust", action="store_true", help="draw the strands alone")
    p.add_argument("--bust", help="a bust mesh (.obj) in the canonical frame instead of the built-in one")


@command("render", "draw strands and the bust from any view to a PNG (CPU renderer)", _configure_render)
def _render(args):
    from hairsketch.core.bust import Bust
    from hairsketch.core.images import save_png
    from hairsketch.core.render import RenderConfig, render

    if not 64 <= args.size <= 4096:
        raise ValueError(f"--size must be between 64 and 4096 pixels, got {args.size}")
    strands = _load_hair(args.file, args.fit)
    bust = None if args.no_bust else (Bust.from_obj(args.bust) if args.bust else Bust.default())
    t0 = time.perf_counter()
    img = render(strands, bust, args.view, RenderConfig(size=args.size))
    save_png(args.out, img)
    print(f"{args.out}: {len(strands)} strands, view {args.view.to_dict()}, {time.perf_counter() - t0:.2f} s")


def _configure_maps(p):
    p.add_argument("file", help=f"strands file: {_HAIR_FORMATS}")
    _add_fit(p)
    p.add_argument("--view", type=_view, default="0,0,0", help="yaw,pitch,roll in degrees")
    p.add_argument("-o", "--out", required=True, help="output PNG: orientation, mask, depth, sketch")
    p.add_argument("--npz", help="also save the arrays (orientation, mask, depth, sketch_map) as .npz")
    p.add_argument("--sketch", help="also save the traced sketch as sketch.json")
    p.add_argument("--seed", type=int, default=0, help="seed of the sketch tracing")
    p.add_argument("--strokes", type=int, default=24, help="number of traced strokes (default 24)")
    p.add_argument(
        "--scale", type=int, default=3, help="pixel zoom of the 128 px maps in the PNG (1..16, default 3)"
    )


@command(
    "maps",
    "the network maps of a hairstyle in a view: orientation, mask, bust depth, traced sketch",
    _configure_maps,
)
def _maps(args):
    import numpy as np

    from hairsketch.cli_checks import check_count
    from hairsketch.core.bust import Bust
    from hairsketch.core.images import depth_to_rgb, mask_to_rgb, orientation_to_rgb, save_png, side_by_side
    from hairsketch.core.raster import hair_maps
    from hairsketch.core.trace import TraceConfig, trace_to_sketch

    check_count("--scale", args.scale, "scale")
    strands = _load_hair(args.file, args.fit)
    bust = Bust.default()
    maps = hair_maps(strands.rotated(args.view), occluder_z=bust.front_z(args.view))
    depth = bust.depth_map(args.view)
    if args.strokes < 0:
        raise ValueError(f"--strokes must be 0 or more, got {args.strokes}")
    config = TraceConfig(n_strokes=args.strokes)
    sketch = trace_to_sketch(maps.orientation, maps.mask, args.view, rng=args.seed, config=config)
    sketch_map, _ = sketch.rasterize()
    sk = orientation_to_rgb(sketch_map)
    sk[maps.mask & ~np.any(sketch_map != 0, axis=0)] = (48, 48, 52)
    pics = [orientation_to_rgb(maps.orientation, maps.mask), mask_to_rgb(maps.mask), depth_to_rgb(depth), sk]
    labels = ["orientation", "mask", "bust depth", f"traced sketch ({len(sketch.strokes)} strokes)"]
    save_png(args.out, side_by_side(pics, labels, scale=args.scale))
    if args.npz:
        np.savez_compressed(
            args.npz, orientation=maps.orientation, mask=maps.mask, depth=depth, sketch_map=sketch_map
        )
    if args.sketch:
        sketch.save(args.sketch)
    print(f"{args.out}: mask {int(maps.mask.sum())} px, {len(sketch.strokes)} traced strokes")


def _configure_convert(p):
    p.add_argument("src", help=f"strands file: {_HAIR_FORMATS}")
    p.add_argument("dst", help=f"output strands file: {_HAIR_FORMATS}")
    _add_fit(p)


@command(
    "convert",
    "convert a strands file between OBJ, USC .data, cyHair .hair, Alembic and USD",
    _configure_convert,
)
def _convert(args):
    from hairsketch.strands.io import save_strands

    strands = _load_hair(args.src, args.fit)
    save_strands(args.dst, strands)
    print(f"{args.dst}: {len(strands)} strands, {strands.n_points} points")


def _configure_voxelize(p):
    p.add_argument("file", help=f"strands file: {_HAIR_FORMATS}")
    p.add_argument("-o", "--out", required=True, help="output field: .npz, or .mat (Hair-GAN layout)")
    _add_fit(p)
    p.add_argument("--scale", choices=["full", "half"], default="full", help="volume resolution")


@command(
    "voxelize", "the 3D orientation field of a strands file (.npz or Hair-GAN .mat)", _configure_voxelize
)
def _voxelize(args):
    from hairsketch.core.field import OrientationField
    from hairsketch.core.frame import box_for
    from hairsketch.core.raster import voxelize

    strands = _load_hair(args.file, args.fit)
    box = box_for(args.scale)
    field = OrientationField(voxelize(strands, box))
    if str(args.out).lower().endswith(".mat"):
        field.to_mat(args.out)
    else:
        field.save(args.out)
    print(f"{args.out}: {int(field.occupancy.sum())} occupied cells of {field.occupancy.size}")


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


def _load_field(path: str):
    from hairsketch.core.field import FieldFileError, OrientationField

    if os.path.isdir(path):
        raise FieldFileError(path, "is a folder, not a field file (.npz or .mat)")
    ext = os.path.splitext(str(path))[1].lower()
    if ext == ".npz":
        return OrientationField.load(path)
    if ext == ".mat":
        return OrientationField.from_mat(path)
    raise FieldFileError(f"{path}: a field is an .npz (hairsketch) or .mat (Hair-GAN / NeuralHDHair) file")


def _configure_grow(p):
    p.add_argument("field", help="3D orientation field: .npz (hairsketch) or .mat (Hair-GAN, NeuralHDHair)")
    p.add_argument("-o", "--out", required=True, help=f"output strands file: {_HAIR_FORMATS}")
    p.add_argument("--roots", type=int, default=10000, help="scalp roots to grow from (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the roots and the second pass (default 0)")
    p.add_argument("--step", type=float, default=0.75, help="step length in cells, below 1 (default 0.75)")
    p.add_argument(
        "--no-second-pass", action="store_true", help="the first pass only: strands from the roots"
    )
    p.add_argument("--simple", action="store_true", help="the simple baseline grower (30 deg stop, one pass)")
    p.add_argument("--bust", help="a bust mesh (.obj) in the canonical frame instead of the built-in one")


@command(
    "grow", "strands grown from a 3D orientation field (paper §4.3): .npz or Hair-GAN .mat", _configure_grow
)
def _grow(args):
    from dataclasses import replace

    from hairsketch.cli_checks import check_count, warn_field_frame
    from hairsketch.core.bust import Bust
    from hairsketch.strands.growth import GrowthConfig, grow_strands
    from hairsketch.strands.io import save_strands
    from hairsketch.strands.simple_grower import simple_config

    check_count("--roots", args.roots, "roots")
    field = _load_field(args.field)
    bust = Bust.from_obj(args.bust) if args.bust else Bust.default()
    warn_field_frame(args.field, field, bust)
    config = GrowthConfig(n_roots=args.roots, seed=args.seed, step=args.step)
    if args.no_second_pass:
        config = replace(config, second_pass=None)
    if args.simple:
        config = simple_config(config)
    t0 = time.perf_counter()
    strands = grow_strands(field, bust, config)
    dt = time.perf_counter() - t0
    save_strands(args.out, strands)
    print(f"{args.out}: {len(strands)} strands, {strands.n_points} points, grown in {dt:.2f} s")


def _configure_train(p):
    p.add_argument("network", choices=["s2o", "o2v", "v2v"], help="which network")
    p.add_argument("--data", required=True, help="dataset folder (`data build`; for v2v, `data build-v2v`)")
    p.add_argument("--out", help="run folder for checkpoint.pt and curves.png (default runs/NETWORK-VARIANT)")
    p.add_argument("--preset", choices=["cpu", "paper", "tiny"], default="cpu", help="network sizes")
    p.add_argument(
        "--variant",
        default="full",
        help="ablation: s2o full|random (random-selection sketches)|residual (corrects the strokes' "
        "diffusion, copies the strokes); o2v full|no_proj|2d; "
        "v2v full|no_proj|2d (2d: the Delanoy-style 2D-only update)",
    )
    p.add_argument("--steps", type=int, default=2000, help="generator steps (default 2000)")
    p.add_argument("--batch", type=int, default=8, help="batch size per process (default 8)")
    p.add_argument("--lr", type=float, default=1e-4, help="Adam learning rate (default 1e-4)")
    p.add_argument(
        "--warmup",
        type=float,
        default=0.0,
        help="fraction of steps on the L2 term alone, no critic (default 0)",
    )
    p.add_argument(
        "--late-from",
        type=float,
        default=0.5,
        help="fraction of steps before the o2v projection/Laplacian terms",
    )
    p.add_argument("--critic-warmup", type=int, default=0, help="critic-only steps after the warm-up")
    p.add_argument("--gan-lr", type=float, default=1.0, help="generator lr factor after the warm-up")
    p.add_argument("--cosine", action="store_true", help="decay the learning rates along a half cosine")
    p.add_argument("--critic-steps", type=int, default=1, help="critic updates per generator update")
    p.add_argument("--adversarial", type=float, default=1.0, help="weight of the WGAN term (paper: 1)")
    p.add_argument(
        "--weight",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a loss weight (s2o: alpha, beta; o2v: iota, kappa, gamma, delta, epsilon; "
        "v2v: those and zeta, ori_mean)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--checkpoint-every", type=int, default=100, help="steps between checkpoints")
    p.add_argument("--val-every", type=int, default=200, help="steps between validations")
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (default: torch's)")
    p.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:N")
    p.add_argument("--restart", action="store_true", help="ignore an existing checkpoint in --out")
    p.add_argument(
        "--stop-after",
        type=int,
        help="end this call after N more steps, counted from the step it starts, resumes or branches at "
        "(the run stays resumable)",
    )
    p.add_argument(
        "--branch-from",
        metavar="CHECKPOINT.pt",
        help="start from another run's checkpoint (same network, preset, batch, seed), at its step",
    )
    p.add_argument(
        "--init",
        metavar="WEIGHTS.pt",
        help="start the generator from these weights (same network, preset, variant): fine-tune",
    )
    p.add_argument("--export", metavar="WEIGHTS.pt", help="at the end, write float16 generator weights here")
    p.add_argument("--best", action="store_true", help="export the best generator on the validation split")


def _weights(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--weight {item!r}: expected NAME=NUMBER") from None
    return out


@command(
    "train",
    "train S2ONet, O2VNet or V2VNet (resumable; data parallel under torchrun)",
    _configure_train,
)
def _train(args):
    from hairsketch.training.loop import TrainConfig, export_weights, finish_distributed, train

    config = TrainConfig(
        network=args.network,
        preset=args.preset,
        variant=args.variant,
        steps=args.steps,
        batch_size=args.batch,
        lr=args.lr,
        critic_steps=args.critic_steps,
        warmup=args.warmup,
        critic_warmup=args.critic_warmup,
        gan_lr=args.gan_lr,
        cosine=args.cosine,
        late_from=args.late_from,
        adversarial=args.adversarial,
        weights=_weights(args.weight),
        seed=args.seed,
        checkpoint_every=args.checkpoint_every,
        val_every=args.val_every,
        threads=args.threads,
        device=args.device,
        init_from=args.init,
    )
    out = args.out or os.path.join("runs", f"{args.network}-{args.variant}")
    try:
        history = train(
            config, args.data, out, not args.restart, stop_after=args.stop_after, branch_from=args.branch_from
        )
    finally:
        finish_distributed()
    if int(os.environ.get("RANK", "0")) == 0:
        last = history["val"][-1] if history["val"] else {}
        figures = ", ".join(f"{k} {v:.4g}" for k, v in last.items() if k != "step")
        done = history["log"][-1]["step"] if history["log"] else 0
        steps = f"{done} steps" + (f" of {config.steps}" if done < config.steps else "")
        print(f"{out}: {steps}, {history['wall']:.0f} s; validation {figures}")
        if args.export:
            export_weights(os.path.join(out, "checkpoint.pt"), args.export, best=args.best, data=args.data)
            print(f"wrote {args.export}")
            if args.network in ("o2v", "v2v"):
                from hairsketch.eval.models import calibrate_weights

                t = calibrate_weights(args.export, args.data)
                print(f"occupancy threshold calibrated on the val split: |v|^2 >= {t}")


#: ``hairsketch eval TARGET``: name -> (help, fn(args), configure(parser)).
_EVAL_TARGETS: dict[str, tuple[str, Callable, Callable]] = {}


def eval_target(name: str, help: str, configure: Callable = lambda parser: None):
    """Register ``fn(args)`` as ``hairsketch eval NAME``; ``configure(parser)`` adds its options."""

    def wrap(fn):
        _EVAL_TARGETS[name] = (help, fn, configure)
        return fn

    return wrap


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
    p.add_argument("--quiet", action="store_true", help="no progress bar")


@eval_target(
    "pipeline", "sketch -> S2ONet -> O2VNet -> strands on held-out styles, rendered", _configure_eval_pipeline
)
def _eval_pipeline(args):
    from hairsketch.eval.pipeline import evaluate_pipeline, format_pipeline_table

    if args.all_views:
        return _eval_pipeline_all_views(args)
    if args.limit is not None or args.json:
        raise ValueError("--limit and --json go with --all-views (without it, --styles sets the count)")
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
    ev = evaluate_all_views(args.data, args.limit, args.split, args.s2o, args.o2v, args.quiet)
    print(format_all_views_table(ev))
    if args.json:
        doc = {**ev, "groups": group_means(ev["rows"]), "s2o": args.s2o, "o2v": args.o2v}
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


def _configure_build(p):
    p.add_argument("sketch", nargs="?", help="sketch.json (mask polygons and strokes, with its view)")
    p.add_argument(
        "--portrait",
        metavar="PHOTO",
        help="build from a photo (the 'portrait' extra): alone, its map goes straight to O2VNet; "
        "with a sketch, the sketch's strokes (and its mask, else the photo's) go through S2ONet",
    )
    p.add_argument("--view", type=_view, help="the portrait's view, yaw,pitch,roll (default: the sketch's)")
    p.add_argument("-o", "--out", required=True, help=f"strands file to write: {_HAIR_FORMATS}")
    p.add_argument("--roots", type=int, default=10000, help="scalp roots to grow from (default 10000)")
    p.add_argument("--field", help="also write the predicted field (.npz)")
    p.add_argument("--maps", help="also write a PNG of the sketch, orientation map and a render")
    p.add_argument("--s2o", default="s2o", help="S2ONet weights: a shipped name or a .pt path")
    p.add_argument("--o2v", default="o2v", help="O2VNet weights: a shipped name or a .pt path")
    p.add_argument(
        "--no-contour", action="store_true", help="grow from the network's field alone, unconstrained"
    )
    p.add_argument(
        "--backend",
        choices=("auto", "numpy", "torch"),
        default="auto",
        help="where the networks run: numpy (no torch import, faster start), torch, or auto "
        "(numpy unless torch is loaded already; default)",
    )


@command(
    "build",
    "single-view pipeline: sketch.json -> S2ONet -> O2VNet -> grown strands; or from a --portrait photo",
    _configure_build,
)
def _build(args):
    from hairsketch.cli_checks import check_count
    from hairsketch.core.sketch import Sketch

    check_count("--roots", args.roots, "roots")
    if args.sketch is None and args.portrait is None:
        raise ValueError("give a sketch.json, a --portrait PHOTO, or both")
    # a bad sketch is refused before the networks load
    sketch = Sketch.load(args.sketch) if args.sketch else None
    from hairsketch.core.field import OrientationField
    from hairsketch.models.contour import ContourConfig
    from hairsketch.models.inference import using_backend
    from hairsketch.pipeline import build_single_view
    from hairsketch.strands.growth import GrowthConfig
    from hairsketch.strands.io import save_strands

    t0 = time.perf_counter()
    growth = GrowthConfig(n_roots=args.roots)
    contour = None if args.no_contour else ContourConfig()
    with using_backend(args.backend):
        if args.portrait:
            res = _build_portrait(args, sketch, growth, contour)
        else:
            _say_view_note(sketch.view, (args.s2o, args.o2v))
            res = build_single_view(sketch, s2o=args.s2o, o2v=args.o2v, growth=growth, contour=contour)
    save_strands(args.out, res.strands)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
    print(f"{args.out}: {len(res.strands)} strands in {time.perf_counter() - t0:.2f} s ({stages})")
    if args.field:
        OrientationField(res.field).save(args.field)
        print(f"wrote {args.field}")
    if args.maps:
        _build_picture(
            res, args.maps, "portrait map" if args.portrait and not args.sketch else "S2ONet orientation"
        )
        print(f"wrote {args.maps}")


def _say_view_note(view, names) -> None:
    """Warn on stderr when ``view`` is outside the views the networks were trained on."""
    from hairsketch.models.inference import view_note

    note = view_note(view, names)
    if note:
        print(f"note: {note}", file=sys.stderr)


def _build_portrait(args, sketch, growth, contour):
    """``build --portrait``: the image path, or with a sketch the strokes path (its mask, else
    the photo's, and its strokes through S2ONet)."""
    from hairsketch.core.frame import View
    from hairsketch.pipeline import build_single_view
    from hairsketch.tools.portrait.build import build_from_portrait, portrait_maps, portrait_sketch

    view = args.view or (sketch.view if sketch else View())
    _say_view_note(view, (args.o2v,) if sketch is None else (args.s2o, args.o2v))
    maps = portrait_maps(args.portrait, view)
    print(
        f"{args.portrait}: face found, scale {maps.alignment.scale:.3f}, angle {maps.alignment.angle:.1f} deg"
        + (f" ({maps.note})" if maps.note else "")
    )
    if sketch is None:
        return build_from_portrait(maps, o2v=args.o2v, growth=growth, contour=contour)
    if sketch.view != view:
        raise ValueError(f"{args.sketch}: the sketch's view {sketch.view} is not the portrait's {view}")
    if not sketch.mask:
        sketch = portrait_sketch(maps, sketch.scaled_to(128).strokes)
    return build_single_view(sketch, s2o=args.s2o, o2v=args.o2v, growth=growth, contour=contour)


def _build_picture(res, path: str, label: str = "S2ONet orientation") -> None:
    import numpy as np

    from hairsketch.core.bust import Bust
    from hairsketch.core.images import orientation_to_rgb, save_png, side_by_side
    from hairsketch.core.render import RenderConfig, render

    img = render(res.strands, Bust.default(), res.view, RenderConfig(size=384))
    up = [
        np.kron(orientation_to_rgb(m, res.mask), np.ones((3, 3, 1), np.uint8))
        for m in (res.sketch_map, res.orientation)
    ]
    save_png(path, side_by_side([*up, img], ["sketch and mask", label, "grown strands"]))


def _configure_replay(p):
    p.add_argument("session", help="a .hairsession file")
    p.add_argument("--check", action="store_true", help="compare every recomputed output with the stored one")
    p.add_argument("--export", metavar="OUT", help=f"write the final strands: {_HAIR_FORMATS}")
    p.add_argument(
        "--update", action="store_true", help="rewrite the stored outputs with the recomputed ones (a re-run)"
    )
    p.add_argument(
        "--chained",
        action="store_true",
        help="with --check: start each operation from the recomputed one before it (a re-run), not from "
        "the recorded one, so differences within tolerance carry on downstream",
    )


@command("replay", "re-run a .hairsession headless; --check exits 1 when an output moved", _configure_replay)
def _replay(args):
    from hairsketch.session.fileformat import SessionFileError, load_session, save_session
    from hairsketch.session.operations import OperationError
    from hairsketch.session.replay import replay

    doc = load_session(args.session)
    n = len(doc["operations"])
    print(f"{args.session}: {n} operations, cursor at {doc['cursor']}")
    t0 = time.perf_counter()
    try:
        chained = args.chained or args.update or not args.check  # rewritten outputs must follow each other
        reports, ops, state = replay(
            doc, check=args.check, on_op=lambda r: print(r.line(), flush=True), chained=chained
        )
    except OperationError as e:
        raise SessionFileError(args.session, str(e)) from None
    failed = [r for r in reports if not r.ok]
    print(
        f"replayed in {time.perf_counter() - t0:.2f} s" + (f"; {len(failed)} regression(s)" if failed else "")
    )
    if args.update:
        save_session(args.session, {**doc, "operations": ops})
        print(f"updated the stored outputs of {args.session}")
    if args.export:
        if state.strands is None:
            raise ValueError(f"{args.session}: no strands at the cursor to export (nothing was built)")
        from hairsketch.strands.io import save_strands

        save_strands(args.export, state.strands)
        print(f"wrote {args.export}: {len(state.strands)} strands")
    if failed and args.check and not args.update:
        first = failed[0]
        moved = ", ".join(f.name for f in first.figures if not f.ok)
        print(f"regression: operation {first.index} ({first.kind}): {moved}", file=sys.stderr)
        raise SystemExit(1)


def _configure_edit(p):
    p.add_argument("source", help="a .hairsession (the tool is recorded) or a strands file")
    tools = ["cut", "trim", "select", "deform", "lengthen", "color", "curl"]
    p.add_argument("tool", choices=tools, help="the tool")
    p.add_argument(
        "--input",
        metavar="JSON",
        help="the tool's params as JSON in the sketch.json pixel frame: stroke, lasso, paint + radius, "
        "handle + target + radius, image_size (default 512 512), view (see docs/SESSION_FORMAT.md)",
    )
    p.add_argument("--select", metavar="JSON", help="select a wisp first with these select params")
    p.add_argument("--front-only", action="store_true", help="cut: only the front layer of hair")
    p.add_argument("--mode", help="trim: subtract or add; select: replace, add, subtract, invert, clear")
    p.add_argument("--factor", type=float, help="lengthen: the length factor (> 0; < 1 shortens)")
    p.add_argument("--root", type=_rgb, help="color: the root colour r,g,b in [0, 1]")
    p.add_argument("--tip", type=_rgb, help="color: the tip colour r,g,b (a root-to-tip gradient)")
    p.add_argument("--texture", help="color: an image (PNG) mapped on the scalp by the roots' UV")
    p.add_argument("--curl-radius", type=float, metavar="MM", help="curl: the curl's radius, millimetres")
    p.add_argument("--curl-period", type=float, metavar="MM", help="curl: one turn's length, millimetres")
    p.add_argument("--roundness", type=float, help="curl: 1 a helix (default), 0 a planar wave")
    p.add_argument("-o", "--out", required=True, help="output: a .hairsession or a strands file")


def _rgb(text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"a colour is r,g,b, got {text!r}") from None
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"a colour is three numbers r,g,b, got {text!r}")
    return vals


@command("edit", "apply an editing tool (cut, trim, select, deform, lengthen, color, curl) from the "
         "command line", _configure_edit)  # fmt: skip
def _edit(args):
    from hairsketch.session.edit_file import edit_file, load_input

    params = load_input(args.input)
    flags = {"front_only": args.front_only or None, "mode": args.mode, "factor": args.factor,
             "root": args.root, "tip": args.tip, "roundness": args.roundness}  # fmt: skip
    for key, mm in (("radius", args.curl_radius), ("period", args.curl_period)):
        flags[key] = None if mm is None else mm / 1000.0
    params.update({k: v for k, v in flags.items() if v is not None})
    if args.texture:
        from hairsketch.core.images import load_rgb

        params["texture"] = (load_rgb(args.texture) / 255.0).astype("float32")
    if args.tool == "select" and "how" not in params and params.get("mode") not in ("invert", "clear"):
        params["how"] = "stroke" if "stroke" in params else "scalp"
    select = None
    if args.select:
        select = load_input(args.select)
        select.setdefault("how", "stroke" if "stroke" in select else "scalp")
    print(edit_file(args.source, args.tool, params, args.out, select))


def _configure_export(p):
    p.add_argument("source", help="a .hairsession (its strands at the cursor) or a strands file")
    p.add_argument("-o", "--out", required=True, help=f"output: {_HAIR_FORMATS}")


@command("export", "write the strands of a session or strands file to another format", _configure_export)
def _export(args):
    from hairsketch.strands.io import save_strands

    if args.source.endswith(".hairsession"):
        from hairsketch.session.session import Session

        strands = Session.load(args.source).state.strands
        if strands is None:
            raise ValueError(f"{args.source}: no strands at the cursor (nothing was built)")
    else:
        strands = _load_hair(args.source)
    save_strands(args.out, strands)
    print(f"wrote {args.out}: {len(strands)} strands, {strands.n_points} points")


def _configure_view(p):
    p.add_argument("file", help=f"a strands file ({_HAIR_FORMATS}) or a .hairsession")
    p.add_argument("--size", default="1280x800", help="window size WIDTHxHEIGHT (default 1280x800)")
    p.add_argument("--samples", type=int, default=4, help="MSAA samples (default 4, 0 for none)")


@command("view", "open a window on strands: drag orbits, right-drag pans, wheel zooms", _configure_view)
def _view_window(args):
    from hairsketch.app.viewer import run_viewer

    parts = args.size.lower().split("x")
    if len(parts) != 2 or not all(v.isdigit() and int(v) >= 16 for v in parts):
        raise ValueError(f"--size must look like 1280x800 (each side >= 16), got {args.size!r}")
    size = (int(parts[0]), int(parts[1]))
    try:
        run_viewer(args.file, size=size, samples=args.samples)
    except RuntimeError as e:
        raise ValueError(str(e)) from None


def _configure_app(p):
    p.add_argument("file", nargs="?", help="a .hairsession to open")
    p.add_argument("--roots", type=int, default=10000, help="scalp roots a build grows (default 10000)")
    p.add_argument(
        "--journal-dir",
        help="folder of the per-window autosave journals (default $XDG_CACHE_HOME/hairsketch)",
    )


@command("app", "the sketching window: mask and strokes on the left, 3D hair on the right", _configure_app)
def _app_window(args):
    from hairsketch.app.main_window import AppConfig, run_app
    from hairsketch.cli_checks import check_count

    check_count("--roots", args.roots, "roots")
    config = AppConfig(roots=args.roots)
    if args.journal_dir:
        from dataclasses import replace
        from pathlib import Path

        config = replace(config, journal_dir=Path(args.journal_dir))
    try:
        run_app(args.file, config)
    except RuntimeError as e:
        raise ValueError(str(e)) from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hairsketch", description="Strand-level 3D hair from 2D sketches (DeepSketchHair)."
    )
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name, (help, fn, configure) in _COMMANDS.items():
        p = sub.add_parser(name, help=help, description=help)
        configure(p)
        p.set_defaults(func=fn)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from hairsketch.cli_checks import guarded

    return guarded(args, parser)
