"""``hairsketch build``: a sketch (or a portrait) to strands."""

from __future__ import annotations

import sys
import time

from hairsketch.cli.common import _HAIR_FORMATS, _view
from hairsketch.cli.registry import command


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
    from hairsketch.cli.checks import check_count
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
