"""Heavy session operations off the UI thread, with progress, stage timings and cancellation.

``Worker.start(kind, state, params)`` runs ``KINDS[kind].compute(state,
params, progress)`` on a thread; the UI thread calls :meth:`Worker.poll`
every frame and gets :class:`WorkerEvent` s back: ``"stage"`` (a stage
began), ``"done"`` (with the finished operation, which the UI records with
``session.record(op)``: the worker never touches the session), ``"error"``
(the exception; user mistakes are ValueErrors with clear messages) and
``"cancelled"``. ``Worker.call(kind, fn)`` runs any ``fn(progress)`` the
same way (work that is not an operation, e.g. finding the face in a photo
before its alignment is accepted); its ``"done"`` event has ``result``.

Before a result is queued, :attr:`Worker.prepare` (when set) runs on the worker's thread with
the outputs (the window computes the new hair's GL upload arrays there), and
:attr:`Worker.on_result` then wakes the window's loop, which takes the result up at once.

Cancellation is cooperative: :meth:`Worker.cancel` sets a flag that the
progress callback checks between stages, raising :class:`Cancelled`; a
result that arrives after a cancel is dropped too. States are immutable,
so the thread reads the state it was given while the UI goes on.

Torch's thread pool is pinned to every core but one for the computation
(:func:`worker_threads`) while the user works the window (:attr:`Worker.in_use`: a drag or a
stroke): spinning torch threads on every core starve the UI thread and software GL, and are
slowed down many times over in turn. While the window is left alone (it draws no frames then,
bar the progress bar's one a second) the computation takes every core, as a plain process does;
the count is set again at each stage.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass, field

from hairsketch.session.operations import KINDS, make_op

__all__ = [
    "Cancelled",
    "Worker",
    "WorkerEvent",
    "format_timings",
    "pin_torch_threads",
    "prefetch",
    "worker_threads",
]


class Cancelled(Exception):
    """Raised inside a computation when the user cancelled it."""


@dataclass(frozen=True)
class WorkerEvent:
    """What happened on the worker: ``type`` is stage, done, error or cancelled.

    stage : the stage name (``type == "stage"``)
    op : the finished operation (``"done"`` of :meth:`Worker.start`)
    result : what the function returned (``"done"`` of :meth:`Worker.call`)
    error : the exception (``"error"``)
    timings : seconds per finished stage so far, in order
    elapsed : seconds since the start
    """

    type: str
    kind: str
    stage: str = ""
    op: dict | None = None
    error: BaseException | None = None
    timings: dict = field(default_factory=dict)
    elapsed: float = 0.0
    result: object = None


def format_timings(timings: dict) -> str:
    """``{"S2ONet": 0.21, ...}`` -> ``"S2ONet 0.21 s, ..."``."""
    return ", ".join(f"{k} {v:.2f} s" for k, v in timings.items())


def worker_threads(cpus: int | None = None) -> int:
    """Torch threads for builds: every core but one (which the UI and software GL keep), at least 1.

    ``HAIRSKETCH_WORKER_THREADS`` overrides it.
    """
    env = _env_threads()
    if env is not None:
        return env
    return max(1, int(_cores() if cpus is None else cpus) - 1)


def _env_threads() -> int | None:
    """``HAIRSKETCH_WORKER_THREADS`` when it is a positive count, else None."""
    env = os.environ.get("HAIRSKETCH_WORKER_THREADS", "")
    return int(env) if env.isdigit() and int(env) > 0 else None


def _cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def pin_torch_threads(n: int) -> None:
    """Limit torch's intra-op threads to ``n`` (process wide; a no-op when torch is absent)."""
    try:
        import torch
    except ImportError:
        return
    if torch.get_num_threads() != n:
        torch.set_num_threads(n)


def prefetch(networks=("s2o", "o2v", "v2v"), roots: int = 10000, threads: int = 1) -> None:
    """Import torch, load the shipped ``networks`` and prepare the bust's tables and ``roots``
    roots, so that the first build starts at once; any failure is left for the build to report."""
    try:
        pin_torch_threads(threads)
        from hairsketch.core.bust import Bust
        from hairsketch.models.inference import load_generator
        from hairsketch.strands.growth_volume import prepare_tables

        bust = Bust.default()
        prepare_tables(bust)
        bust.scalp_roots(int(roots), 0)
        for name in networks:
            load_generator(name)
    except Exception:  # the build itself reports what is missing
        pass


class Worker:
    """One background computation at a time (see the module doc).

    threads : torch threads a computation may use while the window is in use (default
    :func:`worker_threads`); ``idle_threads``: while it is not (default every core, or ``threads``
    when ``HAIRSKETCH_WORKER_THREADS`` or ``threads`` sets the count)
    """

    def __init__(self, threads: int | None = None, idle_threads: int | None = None):
        fixed = threads is not None or _env_threads() is not None
        self.threads = worker_threads() if threads is None else max(1, int(threads))
        if idle_threads is None:
            idle_threads = self.threads if fixed else max(self.threads, _cores())
        self.idle_threads = max(1, int(idle_threads))
        self.in_use = None
        """Called (no arguments, on the worker's thread) at each stage: True while the user works the
        window (a button held), when the computation keeps a core free for it."""
        self._events: queue.Queue[WorkerEvent] = queue.Queue()
        self._results = 0  # result events queued and not yet polled
        self._thread: threading.Thread | None = None
        self._prefetch: threading.Thread | None = None
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self.kind: str | None = None
        self.stage = ""
        self.started = 0.0
        self.prepare = None
        """Called on the worker's thread with ``(kind, outputs)`` of a finished computation before its
        result is queued (the window computes the new hair's upload arrays there); what it raises is
        ignored (the result is not lost, the UI thread does that work itself then)."""
        self.on_result = None
        """Called (on the worker's thread, no arguments) when a result is queued: the window's loop
        wakes to take it up at once."""

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, kind: str, state, params: dict | None = None) -> None:
        """Compute ``kind`` on ``state`` in the background; raises RuntimeError while busy."""
        if self.busy:
            raise RuntimeError(f"a {self.kind} is still running; wait for it or cancel it")
        op = make_op(kind, params)
        self._launch(kind, lambda progress: KINDS[kind].compute(state, op["params"], progress), op)

    def call(self, kind: str, fn) -> None:
        """Run ``fn(progress) -> result`` in the background (not an operation; ``kind`` names it
        in the events); raises RuntimeError while busy."""
        if self.busy:
            raise RuntimeError(f"a {self.kind} is still running; wait for it or cancel it")
        self._launch(kind, fn, None)

    def _launch(self, kind: str, fn, op: dict | None) -> None:
        self._cancel = threading.Event()
        self.kind, self.stage, self.started = kind, "starting", time.perf_counter()
        self._thread = threading.Thread(
            target=self._run, args=(kind, fn, op, self._cancel), name=f"hairsketch-{kind}", daemon=True
        )
        self._thread.start()

    def prefetch(self, networks=("s2o", "o2v", "v2v"), roots: int = 10000) -> None:
        """Load the networks and the bust's tables on a thread now (see :func:`prefetch`);
        a build started meanwhile waits for it rather than doing the same work twice."""
        if self._prefetch is None:
            self._prefetch = threading.Thread(
                target=prefetch,
                args=(tuple(networks), roots, self.threads),
                name="hairsketch-prefetch",
                daemon=True,
            )
            self._prefetch.start()

    @property
    def prefetching(self) -> bool:
        return self._prefetch is not None and self._prefetch.is_alive()

    @property
    def has_events(self) -> bool:
        """Whether :meth:`poll` has something to return."""
        return not self._events.empty()

    @property
    def has_result(self) -> bool:
        """Whether :meth:`poll` has the end of a computation to return (done, error or cancelled),
        not only stage events: the window draws a frame at once for a result, while a stage
        waits for the next progress frame (a frame on a software renderer takes CPU from the build)."""
        return self._results > 0

    def cancel(self) -> bool:
        """Ask the running computation to stop at its next stage; False when idle."""
        if not self.busy:
            return False
        self._cancel.set()
        return True

    def poll(self) -> list[WorkerEvent]:
        """Every event since the last poll, in order (call from the UI thread)."""
        out = []
        while True:
            try:
                ev = self._events.get_nowait()
            except queue.Empty:
                return out
            if ev.type == "stage":
                self.stage = ev.stage
            else:
                with self._lock:
                    self._results -= 1
            out.append(ev)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the computation ends (tests, shutdown); True when it has."""
        if self._thread is not None:
            self._thread.join(timeout)
        return not self.busy

    def _run(self, kind: str, fn, op: dict | None, cancel: threading.Event) -> None:
        t0 = time.perf_counter()
        timings: dict[str, float] = {}
        current = {"name": "prepare", "t": t0}  # before the first stage: loading weights, rasterizing

        def progress(stage) -> None:
            now = time.perf_counter()
            if current["name"] is not None:
                timings[current["name"]] = now - current["t"]
            if cancel.is_set():
                raise Cancelled(kind)
            pin_torch_threads(self.threads_now())
            current["name"], current["t"] = str(stage), now
            self._events.put(WorkerEvent("stage", kind, str(stage), timings=dict(timings), elapsed=now - t0))

        if self._prefetch is not None:
            self._prefetch.join()
        try:
            pin_torch_threads(self.threads_now())
            outputs = fn(progress)
            now = time.perf_counter()
            if current["name"] is not None:
                timings[current["name"]] = now - current["t"]
            if cancel.is_set():
                raise Cancelled(kind)
            if self.prepare is not None:
                try:
                    self.prepare(kind, outputs)
                except Exception:  # noqa: BLE001 (an optimization: the UI thread does it then)
                    pass
            if op is not None:
                op["outputs"] = outputs
            self._result(WorkerEvent("done", kind, op=op, timings=timings, elapsed=now - t0, result=outputs))
        except Cancelled:
            self._result(WorkerEvent("cancelled", kind, timings=timings, elapsed=time.perf_counter() - t0))
        except Exception as e:  # shown in the window, never raised into the UI loop
            self._result(
                WorkerEvent("error", kind, error=e, timings=timings, elapsed=time.perf_counter() - t0)
            )

    def threads_now(self) -> int:
        """Torch threads for the next stage: :attr:`threads` while the window is in use, else
        :attr:`idle_threads`; a failing :attr:`in_use` counts as in use."""
        try:
            busy = self.in_use is not None and bool(self.in_use())
        except Exception:  # noqa: BLE001
            busy = True
        return self.threads if busy else self.idle_threads

    def _result(self, ev: WorkerEvent) -> None:
        with self._lock:
            self._results += 1
        self._events.put(ev)
        if self.on_result is not None:
            self.on_result()
