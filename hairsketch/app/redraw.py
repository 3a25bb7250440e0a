"""When the window draws a frame: only when something changed, so an idle window uses no CPU.

A dearpygui frame costs tens of milliseconds on a software renderer, and a
loop drawing them back to back takes a whole core from the build. The main
loop asks a :class:`FramePacer` before each frame: frames are drawn while
there is input (the pointer, a button or a key changed: the
:class:`~hairsketch.app.input_queue.InputQueue` thread notices without a
frame) and for ``linger`` seconds after it (hover effects, menus; ``busy_linger``, none by
default, while a build runs: the click on Build would linger into the build, and each window
frame on a software renderer takes CPU from it), once when a
panel or the worker has something new to show (a build's stage events do not
keep the window drawing), at ``busy_hz`` while a build runs (the
progress bar), and otherwise once every ``heartbeat`` seconds (a resize or
the close button of a window manager). Between frames the loop sleeps until
input arrives.
"""

from __future__ import annotations

__all__ = ["FramePacer"]


class FramePacer:
    """Decides whether the loop draws a frame now (see the module doc); times in seconds."""

    def __init__(
        self, linger: float = 0.5, busy_hz: float = 1.0, heartbeat: float = 5.0, busy_linger: float = 0.0
    ):
        self.linger, self.busy_hz, self.heartbeat = float(linger), float(busy_hz), float(heartbeat)
        self.busy_linger = float(busy_linger)
        self._until = self._input = float("-inf")
        self._last = float("-inf")
        self.frames = 0
        self.skipped = 0

    def due(self, now: float, activity: bool = False, dirty: bool = False, busy: bool = False) -> bool:
        """Whether to draw at ``now``: ``activity`` input happened, ``dirty`` a panel changed,
        ``busy`` a build or a background render runs."""
        if activity:
            self._input = now
            self._until = now + (self.busy_linger if busy else self.linger)
        elif busy:  # a build started during a linger (the click on Build): the linger is cut short
            self._until = min(self._until, self._input + self.busy_linger)
        if activity or dirty or now < self._until:  # a change is one frame; input lingers
            return True
        if busy and now - self._last >= 1.0 / self.busy_hz:
            return True
        return now - self._last >= self.heartbeat

    def drew(self, now: float) -> None:
        """Note a frame drawn at ``now``."""
        self._last = now
        self.frames += 1

    def wait_s(self, now: float, busy: bool = False) -> float:
        """How long the loop may sleep before asking again (input wakes it earlier)."""
        nxt = self._last + (1.0 / self.busy_hz if busy else self.heartbeat)
        return min(max(nxt - now, 0.0), 0.05)
