"""``hairsketch replay``, ``edit`` and ``export``: sessions and the editing tools headless."""

from __future__ import annotations

import argparse
import sys
import time

from hairsketch.cli.common import _HAIR_FORMATS, _load_hair
from hairsketch.cli.registry import command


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
