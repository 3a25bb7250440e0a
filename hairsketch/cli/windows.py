"""``hairsketch view`` and ``app``: the strand viewer and the sketching window."""

from __future__ import annotations

from hairsketch.cli.common import _HAIR_FORMATS
from hairsketch.cli.registry import command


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
    from hairsketch.cli.checks import check_count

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
