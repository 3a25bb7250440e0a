"""Regenerate samples/sessions/*.hairsession with the real pipeline and the shipped weights.

    .venv/bin/python samples/make_sessions.py

* single_view: the long wavy sketch, built.
* with_undo: the bob sketch, built; then the side-swept sketch replaces it
  and is built too; then one undo, so the file holds a redo branch and its
  cursor sits before the last build.

(The two-view session with a V2VNet edit comes with V2VNet.)
"""

from __future__ import annotations

from pathlib import Path

from hairsketch.core.sketch import Sketch
from hairsketch.session.session import Session

HERE = Path(__file__).resolve().parent
SKETCHES = HERE / "sketches"
BUILD = {"roots": 4000, "seed": 0}  # fewer roots than the default 10,000 keep the files small


def _sketch(name: str) -> dict:
    return {"sketch": Sketch.load(SKETCHES / f"{name}.json").to_dict()}


def main() -> None:
    out = HERE / "sessions"
    out.mkdir(exist_ok=True)
    s = Session({"title": "single view: long wavy", "sketches": ["front_long_wavy.json"]})
    s.do("sketch", _sketch("front_long_wavy"))
    s.do("build", BUILD)
    s.save(out / "single_view.hairsession")

    s = Session({"title": "undo in the history", "sketches": ["front_bob.json", "front_side_swept.json"]})
    s.do("sketch", _sketch("front_bob"))
    s.do("build", BUILD)
    s.do("sketch", _sketch("front_side_swept"))
    s.do("build", BUILD)
    s.undo()
    s.save(out / "with_undo.hairsession")
    for f in sorted(out.glob("*.hairsession")):
        print(f"{f.name}: {f.stat().st_size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
