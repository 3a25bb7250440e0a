"""Checks of the operation data that a session file (anyone's) hands to ``operations.py``.

A session file is checked byte by byte by ``fileformat.py`` (hashes, types of
plain data); what the values *mean* is checked here, before an operation is
applied or recomputed, so that a crafted file with recomputed hashes meets a
one-line :class:`OperationError` and never a ``KeyError`` or a 50 GiB
allocation:

- the kind is registered;
- ``params`` and ``outputs`` are dicts;
- ``build`` and ``edit`` params: ``roots`` an int in 1..HAIRSKETCH_MAX_ROOTS,
  ``seed`` an int, ``s2o``, ``o2v``, ``v2v`` strs, ``contour`` a bool;
- recorded strands: the four arrays of the right dtype kind and shape, within
  the points and strands budget, every number finite (:func:`check_strands`).
"""

from __future__ import annotations

import numpy as np

from hairsketch.limits import limit, over
from hairsketch.session.operations import KINDS, OperationError

__all__ = ["check_op", "check_params", "check_strand_outputs", "GROWTH_PARAMS"]

#: build / edit params and the types each must have (bool is not an int here).
GROWTH_PARAMS = {
    "roots": int,
    "seed": int,
    "s2o": str,
    "o2v": str,
    "v2v": str,
    "contour": bool,
    "outline": str,
}
_INT64 = 2**63


def _type(x) -> str:
    return type(x).__name__


def check_op(op: dict, where: str = "operation") -> None:
    """Refuse an operation whose kind is unknown or whose params or outputs are not dicts."""
    kind = op.get("kind")
    if kind not in KINDS:
        raise OperationError(f"{where}: unknown operation kind {kind!r} (known: {', '.join(KINDS)})")
    for key in ("params", "outputs"):
        if not isinstance(op.get(key), dict):
            raise OperationError(f"{where} ({kind}): {key} must be a mapping, got {_type(op.get(key))}")
    check_params(kind, op["params"], where)


def check_params(kind: str, params: dict, where: str = "operation") -> None:
    """The types and ranges of the params of ``build`` and ``edit`` (others: see ``operations.py``)."""
    if kind not in ("build", "edit"):
        return
    for key, want in GROWTH_PARAMS.items():
        if key not in params:
            continue
        v = params[key]
        ok = isinstance(v, want) and (want is bool or not isinstance(v, bool))
        if not ok:
            raise OperationError(f"{where} ({kind}): params.{key} must be a {want.__name__}, got {_type(v)}")
        if want is int and not -_INT64 <= v < _INT64:
            raise OperationError(f"{where} ({kind}): params.{key} does not fit in int64")
    if kind == "edit" and "outline" in params:  # none recorded: the older "add" (operations.make_op)
        from hairsketch.pipeline import OUTLINES

        if params["outline"] not in OUTLINES:
            choices, got = " or ".join(repr(o) for o in OUTLINES), params["outline"]
            raise OperationError(f"{where} ({kind}): params.outline must be {choices}, got {got!r}")
    roots = params.get("roots", 1)
    if roots < 1:
        raise OperationError(f"{where} ({kind}): params.roots must be at least 1, got {roots}")
    if roots > limit("roots"):
        raise OperationError(f"{where} ({kind}): params.roots is " + over("roots", roots))


def check_strand_outputs(outputs: dict) -> None:
    """Refuse recorded strands that are malformed, over budget or not finite (before any work)."""
    missing = [k for k in ("points", "offsets", "colors", "widths") if k not in outputs]
    if missing:
        raise OperationError(f"the recorded strands lack {missing[0]!r}")
    arrays = {}
    for key, ndim in (("points", 2), ("offsets", 1), ("colors", 2), ("widths", 1)):
        a = outputs[key]
        if not isinstance(a, np.ndarray):
            raise OperationError(f"the recorded strands' {key} is a {_type(a)}, not an array")
        if a.ndim != ndim or a.dtype.kind not in ("iu" if key == "offsets" else "f"):
            raise OperationError(f"the recorded strands' {key} has shape {list(a.shape)} {a.dtype}")
        arrays[key] = a
    points, offsets = arrays["points"], arrays["offsets"]
    if len(offsets) - 1 > limit("strands"):
        raise OperationError("the recorded strands: " + over("strands", len(offsets) - 1, "hold"))
    if len(points) > limit("points"):
        raise OperationError("the recorded strands: " + over("points", len(points), "hold"))
    for key, a in arrays.items():
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            row = int(np.argmin(np.isfinite(a).reshape(len(a), -1).all(axis=1)))
            what = "vertex" if key == "points" else "strand"
            raise OperationError(f"the recorded strands' {key} hold a NaN or infinity ({what} {row})")
