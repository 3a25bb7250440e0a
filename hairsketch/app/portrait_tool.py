"""Placing an imported photo on the bust by hand: a pure state machine, like the sketch tools.

After File > Import portrait... the worker finds the face and fits the
alignment (:func:`hairsketch.tools.portrait.build.locate`); until the user
accepts it, an :class:`AlignTool` holds it and the sketch panel draws the
photo warped by :attr:`AlignTool.alignment`, the detected face box and
landmarks moved with it, and the bust's own landmarks where they should land
(:meth:`AlignTool.overlay`). It is fed, in **panel pixels** (origin top left,
y down, the panel ``panel_size`` pixels square):

* ``press(x, y, rotate)`` / ``drag`` / ``release``: a drag moves the photo;
  with ``rotate`` (Shift held) it turns the photo about the face's centre by
  the angle the pointer swept round it;
* ``wheel(steps, x, y, rotate)``: scales by ``WHEEL_SCALE ** steps`` about
  the pointer; with ``rotate`` (Ctrl held) turns by ``WHEEL_DEGREES`` a step
  about the face's centre;
* ``reset()``: back to the detected alignment.

Every change is :func:`hairsketch.tools.portrait.align.adjust` applied to
the alignment at the press (drags) or the current one (wheel), in the 128 px
sketch frame, so a drag is exact whatever the number of samples.
:meth:`AlignTool.params` is what the ``portrait`` operation records on Accept.
No GUI here: the window draws and records, tests drive the same calls.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hairsketch.core.frame import IMAGE_SIZE, View
from hairsketch.tools.portrait.align import Alignment, adjust, bust_landmarks_px

__all__ = ["AlignTool", "WHEEL_DEGREES", "WHEEL_SCALE"]

WHEEL_SCALE = 1.05
"""Scale factor per wheel step."""
WHEEL_DEGREES = 2.0
"""Rotation per wheel step with Ctrl held, degrees (image axes: clockwise on screen)."""


@dataclass
class AlignTool:
    """The alignment being corrected (module doc).

    detected : the worker's alignment (photo px -> 128 px frame)
    box : (4,) face box ``l, t, r, b`` in photo pixels, or None (no face found)
    landmarks : (5, 2) the face's landmarks in photo pixels, or None
    photo_shape : the photo's (height, width), for the pivot when there are no landmarks
    """

    detected: Alignment
    box: np.ndarray | None = None
    landmarks: np.ndarray | None = None
    view: View = field(default_factory=View)
    photo_shape: tuple = ()
    panel_size: float = 512.0
    note: str = ""
    alignment: Alignment | None = None
    _press: tuple | None = None  # (point (2,) frame px, alignment at the press, rotate, pivot)

    def __post_init__(self):
        if self.alignment is None:
            self.alignment = self.detected

    # -- geometry ---------------------------------------------------------------------
    @property
    def scale(self) -> float:
        """128 px frame pixels per panel pixel."""
        return IMAGE_SIZE / float(self.panel_size)

    def _frame(self, x: float, y: float) -> np.ndarray:
        return np.array([x, y], np.float64) * self.scale

    def pivot(self, alignment: Alignment | None = None) -> np.ndarray:
        """(2,) frame px the rotations turn about: the landmarks' centre, the photo's centre
        when there are none."""
        a = alignment or self.alignment
        if self.landmarks is not None:
            return a.apply(self.landmarks).mean(0)
        if len(self.photo_shape) >= 2:
            return a.apply(np.array([self.photo_shape[1], self.photo_shape[0]], np.float64) / 2)
        return np.array([IMAGE_SIZE / 2, IMAGE_SIZE / 2], np.float64)

    @property
    def active(self) -> bool:
        """Whether a drag is in progress."""
        return self._press is not None

    @property
    def changed(self) -> bool:
        """Whether the alignment differs from the detected one."""
        return not np.array_equal(self.alignment.matrix, self.detected.matrix)

    # -- events ------------------------------------------------------------------------
    def press(self, x: float, y: float, rotate: bool = False) -> None:
        self._press = (self._frame(x, y), self.alignment, bool(rotate), self.pivot())

    def drag(self, x: float, y: float) -> None:
        if self._press is None:
            return
        p0, start, rotate, c = self._press
        p = self._frame(x, y)
        if rotate:
            a, b = p0 - c, p - c
            if min(np.hypot(*a), np.hypot(*b)) < 1e-6:
                return
            deg = np.degrees(np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0]))
            self.alignment = adjust(start, rotate=float(deg), about=tuple(c))
        else:
            self.alignment = adjust(start, move=tuple(p - p0))

    def release(self, x: float, y: float) -> bool:
        """End the drag; True when it moved the photo."""
        if self._press is None:
            return False
        self.drag(x, y)
        start = self._press[1]
        self._press = None
        return not np.array_equal(start.matrix, self.alignment.matrix)

    def wheel(self, steps: float, x: float, y: float, rotate: bool = False) -> None:
        """Scale about the pointer (or, with ``rotate``, turn about the face's centre)."""
        if self._press is not None or not np.isfinite(steps) or steps == 0:
            return
        if rotate:
            self.alignment = adjust(self.alignment, rotate=WHEEL_DEGREES * steps, about=tuple(self.pivot()))
        else:
            k = WHEEL_SCALE ** float(steps)
            self.alignment = adjust(self.alignment, scale=k, about=tuple(self._frame(x, y)))

    def reset(self) -> None:
        self.alignment, self._press = self.detected, None

    # -- output ------------------------------------------------------------------------
    def overlay(self) -> dict:
        """What the panel draws, in panel pixels: ``box`` (4, 2) the face box's corners (in
        order round it, turned with the photo) or None, ``landmarks`` (5, 2) or None, and
        ``target`` (5, 2) the bust's landmarks in the view."""
        size = float(self.panel_size)
        target = bust_landmarks_px(self.view, IMAGE_SIZE) / self.scale
        out = {"box": None, "landmarks": None, "target": target}
        if self.box is not None:
            l, t, r, b = (float(v) for v in self.box)
            out["box"] = self.alignment.apply(np.array([[l, t], [r, t], [r, b], [l, b]]), size)
        if self.landmarks is not None:
            out["landmarks"] = self.alignment.apply(self.landmarks, size)
        return out

    def params(self, image: bytes) -> dict:
        """The ``portrait`` operation's params on Accept: the photo, the view, the alignment."""
        return {"image": image, "view": self.view.to_dict(), "alignment": self.alignment.to_list()}
