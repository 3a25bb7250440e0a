"""Regenerate samples/sketches/*.json: traced sketches of held-out procedural styles.

    .venv/bin/python samples/make_sketches.py

Each style (family, seed ``HELD_OUT_SEED + k``, never in a training set) is
drawn in its view; the sketch is 20 strokes traced on the true orientation
map (as the training sketches are) and the mask's pixel runs as polygons.
"""

from __future__ import annotations

from pathlib import Path

from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.raster import hair_maps
from hairsketch.core.trace import TraceConfig, trace_to_sketch
from hairsketch.strands.styles import generate_style
from hairsketch.strands.styles.held_out import HELD_OUT_SEED

HERE = Path(__file__).resolve().parent / "sketches"
SKETCHES = {
    "front_bob": ("bob", 11, View()),
    "front_long_wavy": ("long_wavy", 12, View()),
    "front_side_swept": ("side_swept", 13, View()),
}


def main() -> None:
    bust = Bust.default()
    HERE.mkdir(exist_ok=True)
    for name, (family, k, view) in SKETCHES.items():
        strands, _ = generate_style(family, HELD_OUT_SEED + k, 10000, 100, bust)
        maps = hair_maps(strands.rotated(view), size=128, occluder_z=bust.front_z(view, 128))
        sketch = trace_to_sketch(maps.orientation, maps.mask, view, k, TraceConfig(n_strokes=20))
        sketch.save(HERE / f"{name}.json")
        print(f"{name}.json: {family}, {len(sketch.strokes)} strokes, {int(maps.mask.sum())} mask pixels")


if __name__ == "__main__":
    main()
