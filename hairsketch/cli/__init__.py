"""The ``hairsketch`` command. Each subcommand is a thin wrapper over library calls, one module per
group of commands (``files``, ``data``, ``train``, ``evaluations``, ``build``, ``session``, ``windows``);
``checks`` is what every command shares around its work (one-line errors, staged outputs)."""

from __future__ import annotations

import argparse

from hairsketch.cli import build, data, evaluations, files, session, train, windows  # noqa: F401 (they register)
from hairsketch.cli.registry import COMMANDS

__all__ = ["ORDER", "build_parser", "main"]

#: The commands in the order ``hairsketch --help`` lists them (any other registered one follows).
ORDER = ("render", "maps", "convert", "voxelize", "data", "grow", "train", "eval", "build", "replay", "edit",
         "export", "view", "app")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hairsketch", description="Strand-level 3D hair from 2D sketches (DeepSketchHair)."
    )
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    names = [n for n in ORDER if n in COMMANDS] + [n for n in COMMANDS if n not in ORDER]
    for name in names:
        help, fn, configure = COMMANDS[name]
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
    from hairsketch.cli.checks import guarded

    return guarded(args, parser)
