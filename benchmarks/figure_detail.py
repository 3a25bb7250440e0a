"""docs/images/detail.png: builds whose growth follows the cells' mean map, and the map itself.

    .venv/bin/python benchmarks/figure_detail.py --index 22 --index 43 \
        [--split val] [--data /work/data/v2] [--size 256] [-o PATH]

For each sample (of ``--split``, built from its own sketch in its own view): a row
without the contour's ``detail`` (the field's steered cells give the map's 2 x 2-pixel
mean, so growth smooths a stroke's turns) and a row with it (the default: growth follows
the map between its pixels in those cells,
:class:`~hairsketch.strands.growth_volume.ImageGuide`). Each row: the sketch (its strokes,
orange, over its outline) or the true hair in the sketch's view, then the build's input
view, the middle of the drawn outline enlarged twice, the side and the back (CPU
renderer). Each label gives the strokes' agreement inside the outline (the all-views
``stroke|strands_drawn``).
"""

from __future__ import annotations

import numpy as np
from samples_args import sample_parser, samples

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, IMAGE_SIZE
from hairsketch.core.images import save_png, side_by_side
from hairsketch.core.raster import hair_maps
from hairsketch.core.render import RenderConfig, render
from hairsketch.eval.all_views import VIEWS, stroke_angle
from hairsketch.models.contour import ContourConfig
from hairsketch.pipeline import build_from_maps
from hairsketch.strands.styles import generate_style


def _sketch(sketch: np.ndarray, mask: np.ndarray, size: int) -> np.ndarray:
    img = np.full((*mask.shape, 3), 24, np.uint8)
    img[np.asarray(mask, bool)] = 90
    img[np.any(np.asarray(sketch) != 0, axis=0)] = (255, 140, 40)
    k = size // mask.shape[0]
    return np.kron(img, np.ones((k, k, 1), np.uint8))


def _around(image: np.ndarray, mask: np.ndarray, n: int) -> np.ndarray:
    """(n, n) pixels of ``image`` (2n, 2n) around the middle of the outline ``mask``: the
    drawn hair enlarged twice."""
    rows, cols = np.nonzero(mask)
    k = image.shape[0] / mask.shape[0]
    r, c = (int(np.clip(k * a.mean() - n / 2, 0, image.shape[0] - n)) for a in (rows, cols))
    return image[r : r + n, c : c + n]


def main() -> None:
    args = sample_parser(__doc__, "docs/images/detail.png").parse_args()
    bust = Bust.default()
    rows = []
    for ds, i, s, rec, view in samples(args, [22]):
        drawn = np.asarray(s["sketch_mask"], bool)
        cfg = ds.manifest["config"]
        true, _ = generate_style(rec["family"], rec["seed"], cfg["n_strands"], cfg["n_vertices"], bust)
        first = {
            False: _sketch(s["sketch"], drawn, args.size),
            True: render(true, bust, view, RenderConfig(size=args.size)),
        }
        for label, detail in (("cell mean", False), ("map (default)", True)):
            built = build_from_maps(
                s["sketch"], s["sketch_mask"], view, bust, contour=ContourConfig(detail=detail)
            )
            shown = hair_maps(built.strands.rotated(view), IMAGE_SIZE, FULL, bust.front_z(view, IMAGE_SIZE))
            agree = stroke_angle(built.sketch_map, shown.orientation, drawn)
            n = args.size
            big = render(built.strands, bust, view, RenderConfig(size=2 * n))
            pics = [first[detail], big[::2, ::2], _around(big, drawn, n)]
            pics += [render(built.strands, bust, VIEWS[v], RenderConfig(size=n)) for v in ("side", "back")]
            names = [
                "the true hair" if detail else "sketch",
                f"{label}: strokes {agree:.1f} deg",
                "the outline's middle, x2",
                "side",
                "back",
            ]
            rows.append(side_by_side(pics, [f"#{i} {rec['family']} {t}" for t in names]))
        print(f"sample {i}: {rec['family']}, {rec['sketch_kind']} sketch at yaw {view.yaw:.0f}")
    save_png(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
