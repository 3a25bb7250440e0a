"""docs/images/app.png: the desktop app on the two-view sample session, after its V2VNet update.

    .venv/bin/python benchmarks/figure_app.py [--session samples/sessions/two_view.hairsession]
        [-o docs/images/app.png]

Starts a private Xvfb display (apt-get install xvfb), opens the session in
the app as a user would (`hairsketch app FILE`), lets the strand view
shade, and saves dearpygui's frame buffer.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from hairsketch.core.images import save_png


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", default="samples/sessions/two_view.hairsession")
    parser.add_argument("-o", "--out", default="docs/images/app.png")
    args = parser.parse_args()
    from hairsketch.app.xvfb import start_xvfb

    started = start_xvfb()
    if started is None:
        raise SystemExit("no Xvfb display: apt-get install xvfb")
    proc, os.environ["DISPLAY"] = started
    try:
        import dearpygui.dearpygui as dpg

        from hairsketch.app.main_window import App, AppConfig

        tmp = Path(tempfile.mkdtemp())
        dpg.create_context()
        app = App(AppConfig(journal=tmp / "a.journal", config_dir=tmp / "config", vsync=False))
        if not app.open_path(Path(args.session)):
            raise SystemExit(f"could not open {args.session}: {app.errors[-1] if app.errors else ''}")
        app.set_show_orientation(True)
        for _ in range(10):
            app.frame()
        app.strand_panel.wait_shading()
        for _ in range(5):
            app.frame()
        save_png(args.out, app.screenshot())
        app.shutdown()
        dpg.destroy_context()
    finally:
        proc.terminate()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
