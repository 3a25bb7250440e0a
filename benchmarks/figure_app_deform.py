"""docs/images/app_deform.png: the app mid-deform (a wisp selected on the scalp, dragged) on a shipped sample.

    .venv/bin/python benchmarks/figure_app_deform.py [--session samples/sessions/single_view.hairsession]
        [-o docs/images/app_deform.png]

Starts a private Xvfb display (apt-get install xvfb), opens the session in
the app, paints a wisp with the Select tool over the front of the scalp,
switches to Deform and drags the wisp's handle sideways without releasing,
then saves dearpygui's frame buffer: the sketch panel shows the handle, the
drag arrow and the moved wisp's strands; the strand view shows the live
preview, the selection highlighted.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from hairsketch.core.images import save_png


def wisp_gesture(strands, view, brush: float):
    """Sketch-pixel brush spot (a root near the front of the scalp) and a drag handle (the wisp's
    middle vertices, averaged) for the strands a brush of ``brush`` pixels selects there."""
    from hairsketch.app.edit_tools import IMAGE_SIZE
    from hairsketch.tools.project import project_points
    from hairsketch.tools.select import paint_mask, select_on_scalp

    xy, depth = project_points(strands.roots, view, IMAGE_SIZE)
    front = depth > np.quantile(depth, 0.9)
    spot = xy[front][np.argmin(np.abs(xy[front, 0] - 0.42 * IMAGE_SIZE[0]))]
    sel = select_on_scalp(strands, paint_mask([spot[None]], brush, IMAGE_SIZE), view)
    mids = strands.offsets[:-1][sel] + (2 * strands.counts[sel]) // 3
    handle, _ = project_points(strands.points[mids], view, IMAGE_SIZE)
    return spot, handle.mean(axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", default="samples/sessions/single_view.hairsession")
    parser.add_argument("-o", "--out", default="docs/images/app_deform.png")
    parser.add_argument("--drag", type=float, nargs=2, default=(-55.0, 5.0), help="sketch px")
    args = parser.parse_args()
    from hairsketch.app.xvfb import start_xvfb

    started = start_xvfb()
    if started is None:
        raise SystemExit("no Xvfb display: apt-get install xvfb")
    proc, os.environ["DISPLAY"] = started
    try:
        import dearpygui.dearpygui as dpg

        from hairsketch.app.main_window import App, AppConfig
        from hairsketch.app.sketch_tools import SKETCH_SIZE

        tmp = Path(tempfile.mkdtemp())
        dpg.create_context()
        app = App(AppConfig(journal=tmp / "a.journal", config_dir=tmp / "config", vsync=False))
        if not app.open_path(Path(args.session)):
            raise SystemExit(f"could not open {args.session}: {app.errors[-1] if app.errors else ''}")
        st = app.session.state
        k = app.sketch_panel.size / SKETCH_SIZE  # sketch px -> panel px
        spot, handle = wisp_gesture(st.strands, st.view, 24.0)
        app.set_tool("select")
        app.set_brush(24.0)
        app.sketch_event("press", *(spot * k))
        app.sketch_event("release", *(spot * k))
        if app.errors:
            raise SystemExit(f"select failed: {app.errors[-1]}")
        app.set_tool("deform")
        app.set_radius(70.0)
        app.sketch_event("press", *(handle * k))
        for t in np.linspace(0.2, 1.0, 5):
            app.sketch_event("drag", *((handle + t * np.array(args.drag)) * k))
            app.frame()
        app.strand_panel.wait_shading()
        app.sketch_panel.wait_backdrop()
        for _ in range(5):
            app.frame()
        save_png(args.out, app.screenshot())
        print(app.messages[-1][1] if app.messages else "")
        app.sketch_event("release", *((handle + np.array(args.drag)) * k))
        print(app.messages[-1][1] if app.messages else "")
        app.shutdown()
        dpg.destroy_context()
    finally:
        proc.terminate()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
