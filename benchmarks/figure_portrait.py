"""docs/images/portrait.png: the astronaut (scikit-image's test photo) through the portrait path.

    .venv/bin/python benchmarks/figure_portrait.py [-o docs/images/portrait.png] [--photo PATH]

Top row: the photo with the detected face box and its five landmarks; the
photo aligned in the sketch's frame with the bust's landmarks (crosses) and
the bust's outline; the automatic hair mask over it; the Gabor orientation's
confidence; the root-to-tip map the networks get. Bottom row: the hair built
on the image path (O2VNet straight from the map), from the front, the side
(yaw 90) and the back (yaw 180), and the photo in the frame beside the front
render, half blended.
"""

from __future__ import annotations

import argparse

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.images import orientation_to_rgb, save_png, side_by_side
from hairsketch.core.render import RenderConfig, render
from hairsketch.strands.growth import GrowthConfig
from hairsketch.tools.portrait.align import bust_landmarks_px
from hairsketch.tools.portrait.build import WORK_SIZE, build_from_portrait, portrait_maps

SIZE = 256


def _marks(img: np.ndarray, points: np.ndarray, box=None, color=(255, 230, 0), cross=False) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    if box is not None:
        d.rectangle([float(x) for x in box], outline=(0, 255, 120), width=2)
    for u, v in points:
        if cross:
            d.line([u - 4, v, u + 4, v], fill=color, width=1)
            d.line([u, v - 4, u, v + 4], fill=color, width=1)
        else:
            d.ellipse([u - 2.5, v - 2.5, u + 2.5, v + 2.5], fill=color)
    return np.asarray(im)


def _fit(img: np.ndarray, side: int = SIZE) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.fromarray(img).resize((side, side), Image.Resampling.BILINEAR))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", default="docs/images/portrait.png")
    parser.add_argument("--photo", help="another photo instead of the astronaut")
    args = parser.parse_args()
    if args.photo:
        source = args.photo
    else:
        from skimage import data

        source = data.astronaut()
    maps = portrait_maps(source)
    bust = Bust.default()
    res = build_from_portrait(maps, bust, growth=GrowthConfig(n_roots=10000))
    k = SIZE / WORK_SIZE
    f = maps.face
    photo = _marks(maps.photo, f.landmarks, f.box)
    outline = np.isfinite(bust.front_z(View(), SIZE))
    edge = outline ^ np.roll(outline, 1, 0) | outline ^ np.roll(outline, 1, 1)
    frame = _fit(maps.frame)
    aligned = frame.copy()
    aligned[edge] = (90, 200, 255)
    aligned = _marks(aligned, bust_landmarks_px(size=SIZE), cross=True)
    aligned = _marks(aligned, maps.alignment.apply(f.landmarks, SIZE), maps.face_box_frame * k)
    m = _fit(maps.frame_mask.astype(np.uint8) * 255) > 127
    masked = np.where(m[..., None], frame, frame // 4)
    conf = np.repeat((_fit((maps.confidence * 255).astype(np.uint8)))[..., None], 3, 2)
    ori = np.kron(orientation_to_rgb(maps.orientation, maps.mask), np.ones((2, 2, 1), np.uint8))
    top = side_by_side(
        [_fit(photo), aligned, masked, conf, ori],
        [
            "photo: face and landmarks",
            "aligned (bust landmarks +)",
            "automatic mask",
            "Gabor confidence",
            "root-to-tip map",
        ],
    )
    rc = RenderConfig(size=SIZE)
    views = [View(), View(90.0, 0.0, 0.0), View(180.0, 0.0, 0.0)]
    pics = [render(res.strands, bust, v, rc) for v in views]
    blend = (0.5 * pics[0].astype(np.float32) + 0.5 * frame.astype(np.float32)).astype(np.uint8)
    bottom = side_by_side(
        [*pics, blend], ["built: front", "side (yaw 90)", "back (yaw 180)", "front over the photo"]
    )
    w = max(top.shape[1], bottom.shape[1])
    pad = lambda a: np.pad(a, ((0, 0), (0, w - a.shape[1]), (0, 0)), constant_values=28)  # noqa: E731
    save_png(args.out, np.concatenate([pad(top), pad(bottom)], axis=0))
    print(f"wrote {args.out}: {len(res.strands)} strands; {maps.note or 'one face'}")


if __name__ == "__main__":
    main()
