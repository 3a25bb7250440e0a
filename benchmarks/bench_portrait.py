"""Speed of the portrait path: detection + alignment, orientation, mask, and the image-path build.

    .venv/bin/python benchmarks/bench_portrait.py [--runs 5] [--threads 2]

On a 1-megapixel photo (scikit-image's astronaut upscaled to 1000 x 1000
and encoded as JPEG) it prints, as one markdown table, the median and the
minimum of ``--runs`` runs after one warm-up of: reading the photo, face
detection + landmarks + the similarity fit (with its refinement) + the warp,
the Gabor orientation (24 orientations, one refinement pass, 512 px), the
automatic mask (GrabCut), the sign propagation, all of ``portrait_maps``,
and the builds: the image path (``build_from_portrait``) against a sketch
build (``build_single_view`` on samples/sketches/front_bob.json), both with
10,000 roots. Targets (issue 16): detection + alignment <= 1 s, orientation
<= 1 s, the image-path build as fast as a sketch build.
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import statistics
from pathlib import Path

import torch
from timing import run_times

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "sketches" / "front_bob.json"


def _time(fn, runs: int) -> tuple[float, float]:
    r = run_times(fn, runs)
    return statistics.median(r.wall), min(r.wall)


def main() -> None:
    import cv2
    from PIL import Image
    from skimage import data

    from hairsketch.core.frame import View
    from hairsketch.core.sketch import Sketch
    from hairsketch.pipeline import build_single_view
    from hairsketch.strands.growth import GrowthConfig
    from hairsketch.tools.portrait.align import align_photo, detect_face, warp
    from hairsketch.tools.portrait.build import WORK_SIZE, build_from_portrait, map_from_angles, portrait_maps
    from hairsketch.tools.portrait.image import read_photo
    from hairsketch.tools.portrait.mask import hair_mask
    from hairsketch.tools.portrait.orientation import gabor_orientation

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    big = cv2.resize(data.astronaut(), (1000, 1000), interpolation=cv2.INTER_CUBIC)
    buf = io.BytesIO()
    Image.fromarray(big).save(buf, format="JPEG", quality=92)
    jpeg = buf.getvalue()
    print(f"machine: {platform.platform()}, {os.cpu_count()} cpus, {args.threads} threads; 1000 x 1000 JPEG")

    photo = read_photo(jpeg)
    face = detect_face(photo)

    def align():
        f = detect_face(photo)
        warp(photo, align_photo(f, View(), photo), WORK_SIZE)

    al = align_photo(face, View(), photo)
    frame, cover = warp(photo, al, WORK_SIZE)
    angle, conf = gabor_orientation(frame)
    maps = portrait_maps(jpeg)
    box = maps.face_box_frame
    sketch = Sketch.load(SAMPLE)
    growth = GrowthConfig(n_roots=10000)
    rows = [
        ("read the photo (decode)", lambda: read_photo(jpeg), ""),
        ("detection + landmarks + alignment + warp", align, "<= 1 s"),
        (
            "Gabor orientation (512 px, 24 orientations, 1 refinement)",
            lambda: gabor_orientation(frame),
            "<= 1 s",
        ),
        ("automatic mask (GrabCut)", lambda: hair_mask(frame, cover, box, conf), ""),
        (
            "sign propagation + 128 px map",
            lambda: map_from_angles(angle, conf, maps.frame_mask, maps.mask),
            "",
        ),
        ("portrait_maps, all of the above", lambda: portrait_maps(jpeg), ""),
        ("image-path build (O2VNet + growth)", lambda: build_from_portrait(maps, growth=growth), "<= sketch"),
        ("sketch build (S2ONet + O2VNet + growth)", lambda: build_single_view(sketch, growth=growth), ""),
    ]
    print("\n| step | median (s) | min (s) | target |\n|---|---|---|---|")
    for name, fn, target in rows:
        med, lo = _time(fn, args.runs)
        print(f"| {name} | {med:.3f} | {lo:.3f} | {target} |", flush=True)
    stages = build_from_portrait(maps, growth=growth).timings
    print("\nimage-path build stages (s): " + ", ".join(f"{k} {v:.3f}" for k, v in stages.items()))
    stages = build_single_view(sketch, growth=growth).timings
    print("sketch build stages (s): " + ", ".join(f"{k} {v:.3f}" for k, v in stages.items()))


if __name__ == "__main__":
    main()
