"""``hairsketch render``, ``maps``, ``convert``, ``voxelize`` and ``grow``: strand and field files."""

from __future__ import annotations

import os
import time

from hairsketch.cli.common import _HAIR_FORMATS, _add_fit, _load_hair, _view
from hairsketch.cli.registry import command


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

    from hairsketch.cli.checks import check_count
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

    from hairsketch.cli.checks import check_count, warn_field_frame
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
