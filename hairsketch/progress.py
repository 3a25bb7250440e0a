"""A small progress bar for long work on a terminal (stderr), silent when not a TTY unless forced."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress(total, "styles") as bar: bar.update(1, note="...")``.

    With ``enabled=False`` it only counts and writes nothing (quiet callers keep one code path).
    """

    def __init__(
        self,
        total: int,
        unit: str = "items",
        desc: str = "",
        stream=None,
        every: float = 0.2,
        enabled: bool = True,
    ):
        self.total, self.unit, self.desc = int(total), unit, desc
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self.done = 0
        self.note = ""
        self._t0 = time.perf_counter()
        self._last = 0.0
        self._last_log = -1e9
        self._logged = -1
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def __enter__(self) -> Progress:
        self._draw(force=True)
        return self

    def __exit__(self, *exc) -> None:
        if not self.enabled:
            return
        if self._tty:
            self._draw(force=True)
            self.stream.write("\n")
        elif self._logged != self.done:
            self._draw(force=True)
        self.stream.flush()

    def update(self, n: int = 1, note: str | None = None) -> None:
        self.done += n
        if note is not None:
            self.note = note
        self._draw()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self._t0

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        width = 28
        fill = int(round(frac * width))
        rate = self.done / self.elapsed if self.elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta_s = "--:--" if eta != eta else f"{int(eta) // 60:d}:{int(eta) % 60:02d}"
        head = f"{self.desc} " if self.desc else ""
        tail = f"  {self.note}" if self.note else ""
        return (
            f"{head}[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} {self.unit}"
            f"  {rate:.2f}/s  ETA {eta_s}{tail}"
        )

    def _draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < self.every and self.done < self.total:
            return
        self._last = now
        if self._tty:
            self.stream.write("\r\x1b[2K" + self.line())
        elif force or now - self._last_log >= 5.0:
            # a log file: one line per 5 s, so nohup logs stay readable
            self._last_log, self._logged = now, self.done
            self.stream.write(self.line() + "\n")
        self.stream.flush()
