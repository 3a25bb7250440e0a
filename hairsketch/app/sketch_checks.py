"""What a sketch lacks before Build, and what looks wrong in it while drawing (pure, no window).

:func:`build_problem` is the one-line reason Build refuses at once (no
worker starts); :func:`sketch_warnings` are the notes the sketch panel shows
while the user draws: strokes that lie outside the mask (S2ONet only reads
the sketch inside it, so they steer nothing), a mask with no strokes yet, and
a view the shipped networks were not trained on.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.sketch import Sketch, fill_polygons

__all__ = ["NO_MASK", "NO_STROKES", "build_problem", "outside_strokes", "sketch_warnings"]

NO_MASK = "Nothing to build from yet: draw the hair's outline with Mask + first, then strokes, then Build."
NO_STROKES = (
    "The mask has no strokes: draw a few with the Stroke tool along the hair flow, root to tip, then Build."
)
CHECK_SIZE = 128  # sketch pixels of the grid the checks run on
OUTSIDE = 0.5  # a stroke with more than this share of its points outside the mask is "outside"


def build_problem(sketch: Sketch | None, photo: bool = False) -> str | None:
    """Why Build cannot start from ``sketch`` (None when it can); ``photo``: a portrait is placed
    in the sketch's view, so a mask with no strokes builds from the photo's map (the image path)."""
    if sketch is None or not sketch.mask:
        return NO_MASK
    if not sketch.strokes and not photo:
        return NO_STROKES
    return None


def outside_strokes(sketch: Sketch, size: int = CHECK_SIZE) -> list[int]:
    """Indices of the strokes of ``sketch`` lying mostly (> OUTSIDE) outside its mask."""
    if not sketch.strokes:
        return []
    s = sketch.scaled_to(size)
    mask = fill_polygons(s.mask, (size, size))
    out = []
    for i, stroke in enumerate(s.strokes):
        p = np.clip(np.floor(np.asarray(stroke, np.float64)).astype(np.int64), 0, size - 1)
        if len(p) and (~mask[p[:, 1], p[:, 0]]).mean() > OUTSIDE:
            out.append(i)
    return out


def sketch_warnings(sketch: Sketch | None, photo: bool = False) -> list[str]:
    """Short notes on ``sketch`` for the panel ([] when it looks fine or is empty); ``photo`` as
    for :func:`build_problem`."""
    if sketch is None:
        return []
    if sketch.strokes and not sketch.mask:
        return ["No mask yet: the strokes need a Mask + outline around them"]
    notes = []
    if sketch.mask and not sketch.strokes and not photo:
        notes.append("The mask has no strokes yet: draw a few along the hair flow")
    bad = outside_strokes(sketch) if sketch.mask else []
    if bad:
        n = len(bad)
        notes.append(
            f"{n} stroke{'s' if n > 1 else ''} outside the mask: only strokes inside it steer the hair"
        )
    if sketch.mask or sketch.strokes:
        from hairsketch.models.inference import view_note

        note = view_note(sketch.view)
        if note:
            notes.append(note[0].upper() + note[1:])
    return notes
