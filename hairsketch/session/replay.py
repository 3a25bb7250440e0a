"""Headless replay of a session: re-run every operation, compare with what was recorded.

``replay(doc)`` folds the log from the empty state, recomputing each
operation's outputs from the state the recomputed log has reached (a true
re-run, as after a code change). With ``check``, each operation is recomputed
from the state the *recorded* log reaches before it (``chained=True``: from the
recomputed log's, as a plain re-run), so each one is judged on its own input: a
difference within the tolerances upstream cannot fail a later operation, and a
regression is named at the operation that made it. (Chained, the two-view sample
failed on another CPU: its build, within tolerance, moved one strand 9 mm, which
moved a cell of the edit's R(Y) by 0.07 and flipped a cell of its field; judged on
the recorded build, the edit's field is within 1e-6.) Where a recorded output no
longer fits the recorded state before it (an output altered upstream), the replay
goes on from the recomputed state. Each recomputed output is
compared with the stored one:

* arrays (maps, fields): the largest absolute difference, within
  ``Tolerances.array``;
* strands: the strand count, within ``Tolerances.count`` (relative); the
  strands matched (strand by strand when the counts agree, else each strand
  of the smaller set with its nearest by root and first segment, so the
  strands one side lacks stay unmatched: a count within the tolerance passes);
  the mean distance between matching vertices (resampled to 16), averaged
  over the matched strands within ``Tolerances.points`` (0.1 cell) and at
  its largest within ``Tolerances.max_points`` (2 cells), so one moved
  strand shows; the largest colour difference of their resampled vertex colours, so
  per-vertex colours count (``Tolerances.colors``) and
  relative width difference (``Tolerances.widths``) of matched strands;
* a cut or a trim (``keep``, ``cut_index``, ``cut_t``, ``n_cut``, ``n_removed``):
  the fraction of strands cut differently (another vertex count kept, or cut at a new point on
  one side only), and the difference of ``n_cut`` and ``n_removed`` over the strand count, within
  ``Tolerances.count``; ``cut_t`` of the strands cut alike within ``Tolerances.array``. A strand
  whose vertex lies within float noise of the stroke or the lasso (the build upstream moved it
  by 1e-6) may fall on the other side: that is no regression, as a strand count within 1% is none;
* an output recorded but not recomputed, or the reverse (deleted strands
  too): a failure;
* anything else: exact equality (timings are never compared).

Before an operation is recomputed, its kind, params and outputs are checked
(``checks.py``): a crafted file meets an :class:`OperationError`.

The report names each operation and every figure that moved.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.frame import FULL
from hairsketch.session.checks import check_op
from hairsketch.session.operations import KINDS, OperationError, State, strands_from

__all__ = ["Figure", "OpReport", "Tolerances", "compare_outputs", "replay", "strand_distance"]

_STRAND_KEYS = ("points", "offsets", "colors", "widths")
_CUT_KEYS = ("keep", "cut_index", "cut_t", "n_cut", "n_removed")
_IGNORED = ("timings",)


@dataclass(frozen=True)
class Tolerances:
    array: float = 1e-3
    """Largest absolute difference of a recorded array (components in [-1, 1])."""
    count: float = 0.01
    """Relative difference of the strand count."""
    points: float = 0.1 * FULL.cell
    """Mean vertex distance of matched strands, world units."""
    max_points: float = 2.0 * FULL.cell
    """Largest mean vertex distance of any one matched strand, world units."""
    colors: float = 1e-3
    """Largest absolute difference of a matched strand's color (linear RGB)."""
    widths: float = 1e-3
    """Largest relative difference of a matched strand's width."""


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


def match_strands(a, b, n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(ia, ib)`` pairing strands of ``a`` and ``b``, each strand used at most once.

    Strand i with strand i when the counts agree (growth is ordered); else each
    strand of the smaller set with the nearest strand of the larger one by
    root *and* first segment (roots are shared by the strands of one scalp
    point, their first segments tell them apart), so the strands that one
    side lacks stay unmatched.
    """
    if len(a) == len(b):
        i = np.arange(len(a))
        return i, i
    return _match_resampled(a.resampled(n), b.resampled(n), n)


def _match_resampled(ra, rb, n: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`match_strands` of strands already resampled to ``n`` vertices each."""
    if len(ra) == len(rb):
        i = np.arange(len(ra))
        return i, i
    small, large = (ra, rb) if len(ra) < len(rb) else (rb, ra)
    ks, kl = _root_keys(small, n), _root_keys(large, n)
    _, j = cKDTree(kl).query(ks)
    j = np.asarray(j, np.int64)
    i = np.arange(len(small))
    keep = np.unique(j, return_index=True)[1]  # the first claim of each strand of the larger set
    i, j = i[keep], j[keep]
    return (i, j) if len(ra) < len(rb) else (j, i)


def _root_keys(r, n: int) -> np.ndarray:
    """(S, 6): the root and the second vertex (the start of the first segment) of strands resampled
    to ``n`` vertices."""
    p = r.points.reshape(-1, n, 3)
    return np.concatenate([p[:, 0], p[:, 1]], axis=1)


def strand_distances(a, b, n: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per matched pair (:func:`match_strands`): the mean distance of the ``n`` resampled vertices,
    and the pairs ``(ia, ib)``."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64)
    return _resampled_distances(a.resampled(n), b.resampled(n), n)


def _resampled_distances(ra, rb, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`strand_distances` of strands already resampled to ``n`` vertices each."""
    ia, ib = _match_resampled(ra, rb, n)
    pa = ra.points.reshape(-1, n, 3)[ia]
    pb = rb.points.reshape(-1, n, 3)[ib]
    return np.linalg.norm(pa - pb, axis=2).mean(axis=1), ia, ib


def strand_distance(a, b, n: int = 16) -> float:
    """Mean distance of matching vertices after resampling to ``n`` (see :func:`match_strands`)."""
    if len(a) == 0 or len(b) == 0:
        return 0.0 if len(a) == len(b) else float("inf")
    d, _, _ = strand_distances(a, b, n)
    return float(d.mean())


def _strand_figures(stored: dict, new: dict, tol: Tolerances) -> list[Figure]:
    present = [k in stored for k in _STRAND_KEYS], [k in new for k in _STRAND_KEYS]
    if not any(present[0]) and not any(present[1]):
        return []
    if not all(present[0]) or not all(present[1]):
        side = "recorded" if not all(present[0]) else "recomputed"
        return [Figure(f"{side} strands missing", float("inf"), 0.0)]
    a, b = strands_from(stored), strands_from(new)
    figs = [Figure("strand count", abs(len(a) - len(b)) / max(len(a), 1), tol.count)]
    if len(a) == 0 or len(b) == 0:
        if len(a) != len(b):
            figs.append(Figure("strand distance", float("inf"), tol.points))
        return figs
    n = 16
    ra, rb = a.resampled(n), b.resampled(n)  # once: matching, distances and colours share them
    d, ia, ib = _resampled_distances(ra, rb, n)
    figs.append(Figure("strand distance", float(d.mean()), tol.points))
    figs.append(Figure("strand max distance", float(d.max()), tol.max_points))
    ca = ra.vertex_colors.reshape(-1, n, 3)[ia].astype(np.float64)
    cb = rb.vertex_colors.reshape(-1, n, 3)[ib].astype(np.float64)
    figs.append(Figure("strand colour max error", float(np.abs(ca - cb).max()), tol.colors))
    wa, wb = a.widths[ia].astype(np.float64), b.widths[ib].astype(np.float64)
    dw = np.abs(wa - wb) / np.maximum(np.abs(wa), 1e-12)
    figs.append(Figure("width max error", float(dw.max()), tol.widths))
    return figs


def _cut_figures(stored: dict, new: dict, tol: Tolerances) -> list[Figure]:
    """A cut's or a trim's figures (module doc); [] unless both sides hold all its outputs."""
    if not all(k in stored and k in new for k in _CUT_KEYS):
        return []
    ka, kb = (np.asarray(o["keep"], np.int64).ravel() for o in (stored, new))
    if ka.shape != kb.shape:
        return [Figure("keep shape", float("inf"), 0.0)]
    n = len(ka)
    cut_a, cut_b = np.zeros(n, bool), np.zeros(n, bool)
    t_a, t_b = np.zeros(n), np.zeros(n)
    for cut, t, o in ((cut_a, t_a, stored), (cut_b, t_b, new)):
        idx = np.asarray(o["cut_index"], np.int64).ravel()
        ts = np.asarray(o["cut_t"], np.float64).ravel()
        if idx.shape != ts.shape or ((idx < 0) | (idx >= n)).any():
            return [Figure("cut_index shape", float("inf"), 0.0)]
        cut[idx], t[idx] = True, ts
    alike = (ka == kb) & (cut_a == cut_b)
    figs = [Figure("strands cut differently", float((~alike).sum() / max(n, 1)), tol.count)]
    both = alike & cut_a
    figs.append(
        Figure("cut_t max error", float(np.abs(t_a - t_b)[both].max()) if both.any() else 0.0, tol.array)
    )
    for k in ("n_cut", "n_removed"):
        figs.append(Figure(f"{k} change", abs(int(stored[k]) - int(new[k])) / max(n, 1), tol.count))
    return figs


def compare_outputs(stored: dict, new: dict, tol: Tolerances = Tolerances()) -> list[Figure]:
    """The figures of one operation (see the module doc)."""
    figs = _strand_figures(stored, new, tol)
    cut = _cut_figures(stored, new, tol)
    figs += cut
    for k in sorted(set(stored) | set(new)):
        if k in _STRAND_KEYS or k in _IGNORED or (cut and k in _CUT_KEYS):
            continue
        if k not in stored or k not in new:
            figs.append(
                Figure(f"{k} {'recorded' if k not in stored else 'recomputed'} missing", float("inf"), 0)
            )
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
    chained: bool | None = None,
) -> tuple[list[OpReport], list[dict], State]:
    """Re-run ``doc``'s operations; returns the reports, the recomputed operations and
    the state at the document's cursor (its operation recomputed). ``chained`` (default: not
    ``check``): each operation starts from the recomputed log's state, else from the recorded
    log's (module doc)."""
    import time

    chained = not check if chained is None else chained
    state = recorded = State()
    at_cursor = state
    reports, ops = [], []
    for i, op in enumerate(doc["operations"]):
        check_op(op, f"operation {i}")
        kind = KINDS[op["kind"]]
        start = state if chained else recorded
        t0 = time.perf_counter()
        try:
            outputs = kind.compute(start, op["params"])
        except OperationError as e:
            raise OperationError(f"operation {i} ({op['kind']}): {e}") from None
        rep = OpReport(i, op["kind"], seconds=time.perf_counter() - t0)
        if check:
            try:
                rep.figures = compare_outputs(op["outputs"], outputs, tolerances)
            except OperationError as e:
                raise OperationError(f"operation {i} ({op['kind']}): the recorded outputs: {e}") from None
        try:
            state = kind.apply(start, op["params"], outputs)
        except OperationError as e:
            raise OperationError(f"operation {i} ({op['kind']}): {e}") from None
        if not chained:
            try:
                recorded = kind.apply(recorded, op["params"], op["outputs"])
            except OperationError:  # the log no longer fits its own recorded state (a regression
                recorded = state  # upstream, reported there): go on from the recomputed one
        ops.append({"kind": op["kind"], "params": op["params"], "outputs": outputs})
        reports.append(rep)
        if on_op:
            on_op(rep)
        if i + 1 == doc["cursor"]:
            at_cursor = state
    return reports, ops, at_cursor
