"""Mouse input by event, not by frame: every pointer move between two frames, in order.

dearpygui reads the mouse once per frame, so on a slow frame (software GL) a
quick curved stroke would become a few straight segments. Here a thread
samples the pointer on a connection of its own to the X server
(``XQueryPointer`` through ctypes, ``libX11``: no extra package) at
``active_hz`` while a button is held and ``idle_hz`` otherwise, and queues
timestamped :class:`Sample` s; each frame drains them all
(:meth:`InputQueue.drain`) and a :class:`PointerTracker` per panel turns
them into press / drag / release events. The thread also notes any change of
pointer, buttons or keys (``XQueryKeymap``), so the window draws frames only
when something happened (:mod:`hairsketch.app.redraw`).

Without X (Wayland, macOS, Windows, or no libX11) the queue falls back to
one sample per frame from dearpygui (:meth:`InputQueue.push_frame`).
"""

from __future__ import annotations

import collections
import ctypes
import ctypes.util
import threading
import time
from dataclasses import dataclass

__all__ = ["InputQueue", "PointerTracker", "Sample", "XPointer"]

LEFT, RIGHT, MIDDLE = 1, 2, 4
"""Button bits of :attr:`Sample.buttons`."""
_X_BUTTONS = ((1 << 8, LEFT), (1 << 9, MIDDLE), (1 << 10, RIGHT))  # Button1Mask .. Button3Mask


@dataclass(frozen=True)
class Sample:
    """One pointer reading: ``t`` seconds (perf_counter), ``x``, ``y`` screen pixels, ``buttons`` bits."""

    t: float
    x: float
    y: float
    buttons: int


class XPointer:
    """The pointer and keyboard state read from the X server on a connection of our own.

    Raises OSError when libX11 or the display cannot be opened.
    """

    def __init__(self, display: str | None = None):
        name = ctypes.util.find_library("X11") or "libX11.so.6"
        self._x = x = ctypes.CDLL(name)
        x.XOpenDisplay.restype = ctypes.c_void_p
        x.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x.XDefaultRootWindow.restype = ctypes.c_ulong
        x.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
        u, i = ctypes.c_ulong, ctypes.c_int
        p = ctypes.POINTER
        x.XQueryPointer.argtypes = [ctypes.c_void_p, u, p(u), p(u), p(i), p(i), p(i), p(i), p(ctypes.c_uint)]
        x.XQueryKeymap.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        x.XCloseDisplay.argtypes = [ctypes.c_void_p]
        self._dpy = x.XOpenDisplay(display.encode() if display else None)
        if not self._dpy:
            raise OSError(f"cannot open the X display {display or ''}")
        self._root = x.XDefaultRootWindow(self._dpy)
        self._w = [ctypes.c_ulong(), ctypes.c_ulong()]
        self._i = [ctypes.c_int() for _ in range(4)]
        self._mask = ctypes.c_uint()
        self._keys = ctypes.create_string_buffer(32)

    def pointer(self) -> tuple[int, int, int]:
        """(x, y, buttons): the pointer on the screen and the :data:`LEFT` ... bits held."""
        w, i = self._w, self._i
        self._x.XQueryPointer(
            self._dpy, self._root, *(ctypes.byref(v) for v in w + i), ctypes.byref(self._mask)
        )
        m = self._mask.value
        return i[0].value, i[1].value, sum(bit for xbit, bit in _X_BUTTONS if m & xbit)

    def keys(self) -> bytes:
        """The 32-byte bitmap of keys held down."""
        self._x.XQueryKeymap(self._dpy, self._keys)
        return self._keys.raw

    def close(self) -> None:
        if self._dpy:
            self._x.XCloseDisplay(self._dpy)
            self._dpy = None


class InputQueue:
    """Timestamped pointer samples between frames (see the module doc).

    ``source``: an object with ``pointer()`` and ``keys()`` (an :class:`XPointer`),
    or None to take one sample per frame from :meth:`push_frame`.
    """

    def __init__(self, source=None, active_hz: float = 250.0, idle_hz: float = 50.0, limit: int = 20000):
        self.source = source
        self.active_hz, self.idle_hz = float(active_hz), float(idle_hz)
        self._samples: collections.deque[Sample] = collections.deque(maxlen=limit)
        self._lock = threading.Lock()
        self._activity = threading.Event()
        self._wakeup = threading.Event()  # ends wait_activity: input, or wake() (no input)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last: tuple | None = None
        self.held = 0
        """The buttons held in the newest sample (bits; 0: none, the user is not dragging)."""

    @classmethod
    def for_display(cls, display: str | None = None) -> InputQueue:
        """A queue sampling the X display (``$DISPLAY``), else one fed per frame."""
        try:
            return cls(XPointer(display))
        except OSError:
            return cls(None)

    @property
    def threaded(self) -> bool:
        """Whether a sampling thread collects moves between frames."""
        return self.source is not None

    def start(self) -> None:
        if self.source is not None and self._thread is None:
            self._thread = threading.Thread(target=self._run, name="hairsketch-input", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
            self._thread = None
        if self.source is not None and hasattr(self.source, "close"):
            self.source.close()

    def push(self, sample: Sample) -> None:
        """Queue one sample (the thread, the per-frame fallback, tests replaying a recording)."""
        with self._lock:
            self._samples.append(sample)
            self.held = int(sample.buttons)
        self._activity.set()
        self._wakeup.set()

    def push_frame(self, x: float, y: float, buttons: int) -> None:
        """The per-frame fallback: queue the frame's pointer when it changed (no thread only)."""
        if self.source is None and (x, y, buttons) != self._last:
            self._last = (x, y, buttons)
            self.push(Sample(time.perf_counter(), float(x), float(y), int(buttons)))

    def drain(self) -> list[Sample]:
        """Every sample since the last drain, oldest first."""
        with self._lock:
            out = list(self._samples)
            self._samples.clear()
        return out

    def take_activity(self) -> bool:
        """Whether the pointer, a button or a key changed since the last call."""
        was = self._activity.is_set()
        self._activity.clear()
        return was

    def wait_activity(self, timeout: float) -> bool:
        """Sleep until something changes or :meth:`wake` is called (or ``timeout`` seconds); True then."""
        woke = self._wakeup.wait(timeout)
        self._wakeup.clear()
        return woke

    def wake(self) -> None:
        """End the loop's :meth:`wait_activity` now without counting as input (any thread: the
        worker's result is taken up at once, not at the loop's next look)."""
        self._wakeup.set()

    def _run(self) -> None:
        last, keys = None, None
        while not self._stop.is_set():
            try:
                x, y, buttons = self.source.pointer()
                k = self.source.keys()
            except Exception:  # the display went away: stop sampling, frames still poll
                return
            if (x, y, buttons) != last:
                last = (x, y, buttons)
                self.push(Sample(time.perf_counter(), float(x), float(y), buttons))
            if k != keys:
                if keys is not None:
                    self._activity.set()
                    self._wakeup.set()
                keys = k
            self._stop.wait(1.0 / (self.active_hz if buttons else self.idle_hz))


class PointerTracker:
    """Turns samples into ``(what, x, y)`` events for one panel: press, drag, release.

    ``button``: the bits that count (a press is the first sample holding one of them);
    coordinates are returned in the panel's own pixels (the sample minus ``origin``).
    A press counts only where ``accept(x, y)`` (inside the panel, nothing over it).
    """

    def __init__(self, button: int = LEFT):
        self.button = button
        self.down: int | None = None
        """The button bit held since the press (None: up)."""

    def feed(self, samples, origin, accept) -> list[tuple[str, float, float, int]]:
        """Events ``(what, x, y, button bit)`` for ``samples`` in order."""
        out = []
        ox, oy = origin
        for s in samples:
            x, y = s.x - ox, s.y - oy
            held = s.buttons & self.button
            if self.down is None:
                if held and accept(x, y):
                    bit = next(b for b in (LEFT, RIGHT, MIDDLE) if held & b)
                    self.down = bit
                    out.append(("press", x, y, bit))
            elif s.buttons & self.down:
                out.append(("drag", x, y, self.down))
            else:
                out.append(("release", x, y, self.down))
                self.down = None
        return out
