"""docs/images/app.png: the desktop app after a build and an update made in the window itself.

    .venv/bin/python benchmarks/figure_app.py [--front samples/sketches/front_bob.json]
        [--side samples/sketches/side_bob_longer.json] [--roots 10000] [-o docs/images/app.png]

Starts a private Xvfb display (apt-get install xvfb) and the app, draws the
front sketch with the window's own tools (Mask + lassos, then strokes, fed
as pointer events in panel pixels), presses Build (the shipped networks, on
the app's worker), turns the sketch view to the side, draws the side sketch,
presses Update (V2VNet), turns the 3D view three-quarters and saves
dearpygui's frame buffer.
"""

from __future__ import annotations

import argparse
import time

from hairsketch.core.images import save_png


def _draw(app, sketch) -> None:
    """Draw ``sketch`` (mask polygons, then strokes) with the app's tools, as a user would."""
    k = app.sketch_panel.tools.scale  # sketch pixels per panel pixel
    s = sketch.scaled_to(512)
    for tool, lines, closed in (("mask_add", s.mask, True), ("stroke", s.strokes, False)):
        app.set_tool(tool)
        for line in lines:
            pts = [(float(x) / k, float(y) / k) for x, y in line]
            app.sketch_event("press", *pts[0])
            for p in pts[1:]:
                app.sketch_event("drag", *p)
            app.sketch_event("release", *(pts[0] if closed else pts[-1]))


def _build(app) -> None:
    app.build()
    while app.worker.busy or app.worker.has_events:
        app.run(max_seconds=0.1)
    if app.errors:
        raise SystemExit(f"the build failed: {app.errors[-1]}")
    print(app.messages[-1][1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--front", default="samples/sketches/front_bob.json")
    parser.add_argument("--side", default="samples/sketches/side_bob_longer.json")
    parser.add_argument("--roots", type=int, default=10000)
    parser.add_argument("-o", "--out", default="docs/images/app.png")
    args = parser.parse_args()
    from hairsketch.app.camera import OrbitCamera
    from hairsketch.app.xvfb import headless_app
    from hairsketch.core.sketch import Sketch

    with headless_app(vsync=False, roots=args.roots) as app:
        front, side = Sketch.load(args.front), Sketch.load(args.side)
        app.set_view(front.view)
        _draw(app, front)
        _build(app)
        app.set_view(side.view)
        _draw(app, side)
        _build(app)
        app.strand_panel.set_camera(OrbitCamera(yaw=-35.0, pitch=8.0, target=(0.0, 1.66, 0.0), distance=1.05))
        app.set_tool("stroke")
        app.run(max_seconds=1.0)
        app.strand_panel.wait_shading()
        app.run(max_seconds=1.0)
        time.sleep(0.2)
        save_png(args.out, app.screenshot())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
