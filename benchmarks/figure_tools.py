"""docs/images/tools.png: each editing tool before and after, from samples/sessions/edited.hairsession.

    .venv/bin/python benchmarks/figure_tools.py [--session samples/sessions/edited.hairsession]
        [--size 256] [-o docs/images/tools.png]

Reads the session's recorded states (no recomputation) and draws, for each
tool, the hair before and after in the view the tool was used in, with the
stroke, lasso or drag drawn over the "before" picture. A selection is shown
by tinting the selected strands; the lengthen panel shows the back selected
(before) and lengthened (after), the curl panel a side selected and curled.
"""

from __future__ import annotations

import argparse

import numpy as np
from PIL import Image, ImageDraw

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.session.session import Session

HIGHLIGHT = (0.75, 0.12, 0.04)


def _states(session: Session):
    """The state after each operation: ``states[i]`` is the state after operation ``i``."""
    out = []
    for i in range(len(session)):
        session.cursor = i + 1
        out.append(session.state)
    return out


def _tinted(state):
    s = state.strands
    if state.selection is None:
        return s
    c = np.array(s.vertex_colors)
    c[np.repeat(state.selection, s.counts)] = HIGHLIGHT
    return s.with_colors(c)


def _overlay(img: np.ndarray, params: dict, scale: float) -> np.ndarray:
    pic = Image.fromarray(img)
    draw = ImageDraw.Draw(pic)
    red, yellow = (255, 70, 50), (255, 220, 60)

    def pts(poly):
        return [(float(x) * scale, float(y) * scale) for x, y in np.asarray(poly, np.float64)]

    if "stroke" in params:
        draw.line(pts(params["stroke"]), fill=red, width=2)
    lasso = params.get("lasso")
    if lasso is not None:
        arr = np.asarray(lasso, dtype=object)
        polys = [lasso] if np.asarray(lasso[0][0]).ndim == 0 else lasso
        del arr
        for poly in polys:
            p = pts(poly)
            draw.line(p + p[:1], fill=yellow, width=2)
    if "handle" in params:
        (hx, hy), (tx, ty) = pts([params["handle"], params["target"]])
        r = float(params.get("radius", 0)) * scale
        draw.ellipse([hx - r, hy - r, hx + r, hy + r], outline=yellow, width=1)
        draw.line([(hx, hy), (tx, ty)], fill=red, width=3)
        draw.ellipse([tx - 4, ty - 4, tx + 4, ty + 4], fill=red)
    return np.asarray(pic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", default="samples/sessions/edited.hairsession")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("-o", "--out", default="docs/images/tools.png")
    args = parser.parse_args()
    s = Session.load(args.session)
    ops, states = s.operations, _states(s)
    bust, rc = Bust.default(), RenderConfig(size=args.size)
    scale = args.size / 512.0

    def view_of(i):
        v = ops[i]["params"].get("view")
        return View.from_dict(v) if v else View()

    def pic(state, view, params=None):
        img = render(_tinted(state), bust, view, rc)
        return _overlay(img, params, scale) if params else img

    kinds = [op["kind"] for op in ops]
    panels, labels = [], []

    def pair(before_i, after_i, view, label, params=None):
        panels.extend([pic(states[before_i], view, params), pic(states[after_i], view)])
        labels.extend([f"{label}: before", f"{label}: after"])

    for kind, label in [("cut", "cut bangs (front layer)"), ("trim", "trim the silhouette"),
                        ("select", "select on the scalp"), ("deform", "deform forward")]:  # fmt: skip
        if kind in kinds:
            i = kinds.index(kind)
            pair(i - 1, i, view_of(i), label, ops[i]["params"])
    if "lengthen" in kinds:
        i = kinds.index("lengthen")
        back = view_of(i - 1)
        panels.extend([pic(states[i - 1], back, ops[i - 1]["params"]), pic(states[i], back)])
        labels.extend(["lengthen the back: selected", f"lengthen x{ops[i]['params']['factor']:g}: after"])
    if "color" in kinds:
        i = kinds.index("color")
        pair(i - 1, i, View(30.0), "colour the ends")
    if "curl" in kinds:
        i = kinds.index("curl")
        r, period = ops[i]["params"]["radius"] * 1000, ops[i]["params"]["period"] * 1000
        pair(i - 1, i, View(-30.0), f"curl the selected side ({r:g} mm, a turn {period:g} mm)")
    half = len(panels) // 2
    rows = [side_by_side(panels[:half], labels[:half]), side_by_side(panels[half:], labels[half:])]
    save_png(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
