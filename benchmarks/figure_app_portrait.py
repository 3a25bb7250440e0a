"""docs/images/portrait_app.png: the app importing a portrait (the astronaut of scikit-image).

    .venv/bin/python benchmarks/figure_app_portrait.py [-o docs/images/portrait_app.png] [--roots 10000]

Starts a private Xvfb display (apt-get install xvfb), imports the photo with
File > Import portrait's action, and takes the sketch panel while the
alignment waits to be accepted (the photo, the detected face box in green, its
landmarks in yellow, the bust's landmarks as cyan crosses); then accepts,
builds on the image path, and takes the whole window: the automatic mask as the
sketch's, the photo's root-to-tip map as short lines over it (white dot at the
tip end), the built hair in the 3D view. The two are put side by side and
saved (with a 256-colour palette when needed to stay under 290 kB).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", default="docs/images/portrait_app.png")
    parser.add_argument("--roots", type=int, default=10000)
    parser.add_argument("--opacity", type=float, default=0.45)
    args = parser.parse_args()
    from PIL import Image
    from skimage import data

    from hairsketch.app.xvfb import start_xvfb

    started = start_xvfb()
    if started is None:
        raise SystemExit("no Xvfb display: apt-get install xvfb")
    proc, os.environ["DISPLAY"] = started
    try:
        import dearpygui.dearpygui as dpg

        from hairsketch.app.main_window import App, AppConfig

        tmp = Path(tempfile.mkdtemp())
        photo = tmp / "astronaut.jpg"
        Image.fromarray(data.astronaut()).save(photo, quality=92)
        dpg.create_context()
        app = App(AppConfig(journal_dir=tmp / "journals", config_dir=tmp / "config", vsync=False))
        app.config = replace(app.config, roots=args.roots)

        def settle():
            while app.worker.busy:
                app.frame()
            app.strand_panel.wait_shading()
            app.sketch_panel.wait_backdrop()
            for _ in range(5):
                app.frame()

        def panel(img):
            x0, y0 = (int(v) for v in dpg.get_item_rect_min(app.sketch_panel.drawlist))
            n = app.sketch_panel.size
            return img[y0 : y0 + n, x0 : x0 + n]

        settle()
        app.import_portrait(str(photo))
        settle()
        if app.aligning is None:
            raise SystemExit(f"no alignment: {app.errors[-1] if app.errors else app.messages[-1]}")
        print(app.messages[-1][1])
        aligning = panel(app.screenshot())
        app.accept_alignment()
        settle()
        app.set_photo_opacity(args.opacity)
        app.build()
        settle()
        print(app.messages[-1][1])
        if app.errors:
            raise SystemExit(app.errors[-1])
        window = app.screenshot()
        app.shutdown()
        dpg.destroy_context()
    finally:
        proc.terminate()
    h = window.shape[0]
    left = np.full((h, aligning.shape[1] + 16, 3), 30, np.uint8)
    top = (h - aligning.shape[0]) // 2
    left[top : top + aligning.shape[0], 8 : 8 + aligning.shape[1]] = aligning
    both = Image.fromarray(np.concatenate([left, window], axis=1))
    both = both.resize((both.width * 3 // 4, both.height * 3 // 4), Image.Resampling.LANCZOS)
    both.save(args.out, optimize=True)
    if os.path.getsize(args.out) > 290e3:  # a palette keeps it small; octree keeps the overlay's colours
        small = both.quantize(256, method=Image.Quantize.FASTOCTREE)  # no dither: a dithered one is 310 kB
        small.save(args.out, optimize=True)
    print(f"wrote {args.out} ({os.path.getsize(args.out) / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
