"""docs/images/thicken.png: builds without and with the thin locks made solid, front, side and back.

    .venv/bin/python benchmarks/figure_thicken.py --index 44 --index 10 \
        [--split val] [--data /work/data/v2] [-o PATH]

For each sample (of ``--split``, built from its own sketch in its own view), a row
of the build without :mod:`hairsketch.strands.thicken` and a row with the growth's
default (``GrowthConfig().thicken``); CPU renderer, 256 px. Cyan: the hair's
interior pixels that at most three strands cross (the all-views *thin hair*
figure, :func:`hairsketch.eval.all_views.thin_hair`, in each label).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from samples_args import sample_parser, samples

from hairsketch.core.bust import Bust
from hairsketch.core.images import save_png, side_by_side, tint
from hairsketch.core.render import RenderConfig, render
from hairsketch.eval.all_views import VIEWS, render_views, thin_pixels
from hairsketch.pipeline import build_from_maps
from hairsketch.strands.growth import GrowthConfig


def _row(strands, bust, label: str, size: int) -> np.ndarray:
    views = render_views(strands, bust)
    pics, labels = [], []
    for name, v in VIEWS.items():
        few = thin_pixels(views[name].counts, views[name].maps.mask)
        pics.append(tint(render(strands, bust, v, RenderConfig(size=size)), few, (40, 220, 230)))
        labels.append(f"{label} {name}: thin {views[name].thin:.3f}, {len(strands)} strands")
    return side_by_side(pics, labels)


def main() -> None:
    args = sample_parser(__doc__, "docs/images/thicken.png").parse_args()
    bust = Bust.default()
    rows = []
    for _, i, s, rec, view in samples(args, [44]):
        for label, growth in (("without", replace(GrowthConfig(), thicken=None)), ("with", GrowthConfig())):
            built = build_from_maps(s["sketch"], s["sketch_mask"], view, bust, growth=growth)
            rows.append(_row(built.strands, bust, f"#{i} {rec['family']} {label}", args.size))
        print(f"sample {i}: {rec['family']}, {rec['sketch_kind']} sketch at yaw {view.yaw:.0f}")
    save_png(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
