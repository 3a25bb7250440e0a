"""Regenerate samples/sessions/*.hairsession with the real pipeline and the shipped weights.

    .venv/bin/python samples/make_sessions.py [NAME ...]     # default: all three

* single_view: the long wavy sketch, built.
* with_undo: the bob sketch, built; then the side-swept sketch replaces it
  and is built too; then one undo, so the file holds a redo branch and its
  cursor sits before the last build.
* two_view: the bob sketch, built; the bust turned to the side (yaw 90);
  there, the hair's silhouette lengthened 20 px behind the head with five
  strokes down into it (written as sketches/side_bob_longer.json), and a
  V2VNet edit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hairsketch.core.frame import View
from hairsketch.core.raster import hair_maps
from hairsketch.core.sketch import Sketch
from hairsketch.eval_multiview import lengthened_sketch
from hairsketch.session.session import Session

HERE = Path(__file__).resolve().parent
SKETCHES = HERE / "sketches"
BUILD = {"roots": 4000, "seed": 0}  # fewer roots than the default 10,000 keep the files small


def _sketch(name: str) -> dict:
    return {"sketch": Sketch.load(SKETCHES / f"{name}.json").to_dict()}


def main(names: list[str]) -> None:
    out = HERE / "sessions"
    out.mkdir(exist_ok=True)
    for name in names:
        MAKERS[name](out)
    for f in sorted(out.glob("*.hairsession")):
        print(f"{f.name}: {f.stat().st_size / 1e6:.1f} MB")


def single_view(out: Path) -> None:
    s = Session({"title": "single view: long wavy", "sketches": ["front_long_wavy.json"]})
    s.do("sketch", _sketch("front_long_wavy"))
    s.do("build", BUILD)
    s.save(out / "single_view.hairsession")


def with_undo(out: Path) -> None:
    s = Session({"title": "undo in the history", "sketches": ["front_bob.json", "front_side_swept.json"]})
    s.do("sketch", _sketch("front_bob"))
    s.do("build", BUILD)
    s.do("sketch", _sketch("front_side_swept"))
    s.do("build", BUILD)
    s.undo()
    s.save(out / "with_undo.hairsession")


def two_view(out: Path) -> None:
    s = Session({"title": "two views: a V2VNet edit", "sketches": ["front_bob.json", "side_bob_longer.json"]})
    s.do("sketch", _sketch("front_bob"))
    s.do("build", BUILD)
    side = View(90.0)
    s.do("view", side.to_dict())
    silhouette = np.asarray(hair_maps(s.state.strands.rotated(side)).mask)
    edit = lengthened_sketch(silhouette, side, 20)
    edit.save(SKETCHES / "side_bob_longer.json")
    s.do("sketch", {"sketch": edit.to_dict()})
    s.do("edit", BUILD)
    s.save(out / "two_view.hairsession")


MAKERS = {"single_view": single_view, "with_undo": with_undo, "two_view": two_view}

if __name__ == "__main__":
    unknown = sorted(set(sys.argv[1:]) - set(MAKERS))
    if unknown:
        raise SystemExit(f"unknown session {', '.join(unknown)}; choose from {', '.join(MAKERS)}")
    main(sys.argv[1:] or list(MAKERS))
