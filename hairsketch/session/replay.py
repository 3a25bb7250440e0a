"""Headless replay of a session: re-run every operation, compare with what was recorded.

``replay(doc)`` folds the log from the empty state, recomputing each
operation's outputs from the state the recomputed log has reached (a true
re-run, as after a code change). With ``check``, each recomputed output is
compared with the stored one:

* arrays (maps, fields): the largest absolute difference, within
  ``Tolerances.array``;
* strands: the strand count, within ``Tolerances.count`` (relative), and
  the mean distance between matching vertices (strand by strand when the
  counts agree, else matched by nearest root; resampled to 16 vertices),
  within ``Tolerances.points``
  (world units; 0.1 cell by default), and the mean absolute difference of
  their resampled vertex colours, within ``Tolerances.array``;
* anything else: exact equality (timings are never compared).

The report names each operation and every figure that moved.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.frame import FULL
from hairsketch.session.operations import KINDS, State, strands_from

__all__ = ["Figure", "OpReport", "Tolerances", "compare_outputs", "replay", "strand_distance"]

_STRAND_KEYS = ("points", "offsets", "colors", "widths")
_IGNORED = ("timings",)


@dataclass(frozen=True)
class Tolerances:
    array: float = 1e-3
    """Largest absolute difference of a recorded array (components in [-1, 1])."""
    count: float = 0.01
    """Relative difference of the strand count."""
    points: float = 0.1 * FULL.cell
    """Mean vertex distance of matched strands, world units."""


@dataclass(frozen=True)
class Figure:
    name: str
    value: float
    tolerance: float

    @property
    def ok(self) -> bool:
        return bool(self.value <= self.tolerance)


@dataclass
class OpReport:
    index: int
    kind: str
    figures: list[Figure] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(f.ok for f in self.figures)

    def line(self) -> str:
        figs = ", ".join(
            f"{f.name} {f.value:.3g}{'' if f.ok else f' > {f.tolerance:.3g} MOVED'}" for f in self.figures
        )
        return f"{self.index:>3} {self.kind:<8} {'ok  ' if self.ok else 'FAIL'} {self.seconds:6.2f} s  {figs}"


def strand_distance(a, b, n: int = 16, colors: bool = False):
    """Mean distance of matching vertices after resampling to ``n``: strand i with
    strand i when the counts agree (growth is ordered), else by nearest root (a to b).
    ``colors``: also the mean absolute difference of their (resampled) vertex colours,
    returned as a pair."""
    if len(a) == 0 or len(b) == 0:
        d = 0.0 if len(a) == len(b) else float("inf")
        return (d, d) if colors else d
    ra, rb = a.resampled(n), b.resampled(n)
    if len(a) == len(b):
        j = np.arange(len(b))
    else:
        _, j = cKDTree(rb.roots).query(ra.roots)
    pa = ra.points.reshape(-1, n, 3)
    pb = rb.points.reshape(-1, n, 3)[j]
    dist = float(np.linalg.norm(pa - pb, axis=2).mean())
    if not colors:
        return dist
    ca = ra.vertex_colors.reshape(-1, n, 3).astype(np.float64)
    cb = rb.vertex_colors.reshape(-1, n, 3)[j].astype(np.float64)
    return dist, float(np.abs(ca - cb).mean())


def compare_outputs(stored: dict, new: dict, tol: Tolerances = Tolerances()) -> list[Figure]:
    """The figures of one operation (see the module doc)."""
    figs: list[Figure] = []
    if all(k in stored for k in _STRAND_KEYS):
        a, b = strands_from(stored), strands_from(new)
        figs.append(Figure("strand count", abs(len(a) - len(b)) / max(len(a), 1), tol.count))
        dist, color = strand_distance(a, b, colors=True)
        figs.append(Figure("strand distance", dist, tol.points))
        figs.append(Figure("strand colour", color, tol.array))
    for k in sorted(set(stored) | set(new)):
        if k in _STRAND_KEYS or k in _IGNORED:
            continue
        x, y = stored.get(k), new.get(k)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray)) or x.shape != y.shape:
                figs.append(Figure(f"{k} shape", float("inf"), 0.0))
                continue
            diff = np.abs(x.astype(np.float64) - y.astype(np.float64))
            figs.append(Figure(f"{k} max error", float(diff.max()) if diff.size else 0.0, tol.array))
        elif x != y:
            figs.append(Figure(f"{k} changed", 1.0, 0.0))
    return figs


def replay(
    doc: dict,
    check: bool = True,
    tolerances: Tolerances = Tolerances(),
    on_op: Callable[[OpReport], None] | None = None,
) -> tuple[list[OpReport], list[dict], State]:
    """Re-run ``doc``'s operations; returns the reports, the recomputed operations and
    the state at the document's cursor (recomputed)."""
    import time

    state = State()
    at_cursor = state
    reports, ops = [], []
    for i, op in enumerate(doc["operations"]):
        kind = KINDS[op["kind"]]
        t0 = time.perf_counter()
        outputs = kind.compute(state, op["params"])
        rep = OpReport(i, op["kind"], seconds=time.perf_counter() - t0)
        if check:
            rep.figures = compare_outputs(op["outputs"], outputs, tolerances)
        state = kind.apply(state, op["params"], outputs)
        ops.append({"kind": op["kind"], "params": op["params"], "outputs": outputs})
        reports.append(rep)
        if on_op:
            on_op(rep)
        if i + 1 == doc["cursor"]:
            at_cursor = state
    return reports, ops, at_cursor
