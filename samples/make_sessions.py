"""Regenerate samples/sessions/*.hairsession with the real pipeline and the shipped weights.

    .venv/bin/python samples/make_sessions.py [NAME ...]     # default: all three

* single_view: the long wavy sketch, built.
* with_undo: the bob sketch, built; then the side-swept sketch replaces it
  and is built too; then one undo, so the file holds a redo branch and its
  cursor sits before the last build.
* two_view: the bob sketch, built; the bust turned to the side (yaw 90);
  there, the hair's outline (what the app starts the view's mask from)
  lengthened 20 px behind the head with five strokes down into it (written
  as sketches/side_bob_longer.json), and a V2VNet edit, its mask the hair's
  outline in full (``outline: "full"``).
* edited: the side-swept sketch, built; then every editing tool once: the
  bangs cut at the brows (front layer only), the flared ends trimmed off the
  silhouette, a wisp over the right temple selected on the scalp in the side
  view and deformed forward, the back selected from behind and lengthened by
  1.3, the ends coloured (the hair's brown at the roots to copper
  at the tips, on all hair), and the hair over the left temple selected
  from the front and curled (5 mm ringlets, a turn per 22 mm).
  The strokes and lassos are ``EDITS`` below (sketch.json pixels, 512 x 512).

``two_view_before_outline.hairsession`` is not made here: it is the two-view
session as recorded before an ``edit`` wrote its ``outline`` (its mask joined
to the hair's silhouette), kept as written so that the replay tests show
such sessions replaying as they were.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch
from hairsketch.eval.multiview import lengthened_sketch
from hairsketch.pipeline import hair_outline
from hairsketch.session.session import Session

HERE = Path(__file__).resolve().parent
SKETCHES = HERE / "sketches"
BUILD = {"roots": 4000, "seed": 0}  # fewer roots than the default 10,000 keep the files small


def _sketch(name: str) -> dict:
    return {"sketch": Sketch.load(SKETCHES / f"{name}.json").to_dict()}


#: Torch threads the samples are made with; tests/test_replay.py replays them with the same count,
#: so the regression check compares like with like on any machine (a convolution's sums are
#: ordered by its threads; test_replay also checks one sample against another count).
THREADS = 2


def main(names: list[str]) -> None:
    import torch

    torch.set_num_threads(THREADS)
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
    edit = lengthened_sketch(hair_outline(s.state.strands, side), side, 20)
    edit.save(SKETCHES / "side_bob_longer.json")
    s.do("sketch", {"sketch": edit.to_dict()})
    s.do("edit", BUILD)
    s.save(out / "two_view.hairsession")


#: The edited sample's tool params, in the 512 x 512 pixel frame of each view.
SIZE = [512, 512]


def _box(x0, y0, x1, y1) -> list[list[float]]:
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


_F = {"view": View().to_dict(), "image_size": SIZE}
_S = {"view": View(90.0).to_dict(), "image_size": SIZE}
_B = {"view": View(180.0).to_dict(), "image_size": SIZE}
EDITS = [
    ("cut", {"stroke": [[200, 128], [262, 132], [330, 128]], "front_only": True, **_F}),
    ("trim", {"lasso": [_box(90, 335, 215, 430), _box(315, 335, 440, 430)], **_F}),
    ("select", {"how": "scalp", "lasso": _box(270, 60, 340, 135), **_S}),
    ("deform", {"handle": [300, 250], "target": [350, 232], "radius": 70.0, **_S}),
    ("select", {"how": "scalp", "lasso": _box(160, 50, 350, 150), **_B}),
    ("lengthen", {"factor": 1.3}),
    ("select", {"mode": "clear"}),
    ("color", {"root": [0.085, 0.05, 0.028], "tip": [0.3, 0.16, 0.06]}),
    ("select", {"how": "scalp", "lasso": _box(130, 60, 250, 190), **_F}),
    ("curl", {"radius": 0.005, "period": 0.022, "roundness": 1.0}),
]


def edited(out: Path) -> None:
    s = Session({"title": "every editing tool once", "sketches": ["front_side_swept.json"]})
    s.do("sketch", _sketch("front_side_swept"))
    s.do("build", BUILD)
    for kind, params in EDITS:
        s.do(kind, params)
    s.save(out / "edited.hairsession")


MAKERS = {"single_view": single_view, "with_undo": with_undo, "two_view": two_view, "edited": edited}

if __name__ == "__main__":
    unknown = sorted(set(sys.argv[1:]) - set(MAKERS))
    if unknown:
        raise SystemExit(f"unknown session {', '.join(unknown)}; choose from {', '.join(MAKERS)}")
    main(sys.argv[1:] or list(MAKERS))
