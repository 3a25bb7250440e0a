"""Input checks and the bust rule shared by the deform, lengthen and colour tools.

Every check raises :class:`ToolError` with a one-line message that names the
tool and the problem. The bust rule: no vertex but a root lies inside the bust
(``Bust.sdf < 0``); a tool that moves or adds vertices pushes the ones that
went inside out to :data:`BUST_OFFSET` along the bust's distance gradient.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL
from hairsketch.core.strands import Strands
from hairsketch.strands.growth_volume import Collider
from hairsketch.tools.errors import ToolError

__all__ = ["BUST_OFFSET", "check_hair", "check_selection", "check_rgb", "check_number", "push_out_of_bust"]

#: Distance (world units) outside the bust that pushed vertices land at (the growth's 0.2 cell).
BUST_OFFSET = 0.2 * FULL.cell


def check_hair(strands, tool: str) -> Strands:
    """The strands, or :class:`ToolError` when there is no hair yet."""
    if strands is None or not isinstance(strands, Strands) or len(strands) == 0:
        raise ToolError(f"{tool}: there is no hair yet (build the hair first)")
    return strands


def check_selection(selection, n: int, tool: str, *, allow_none: bool = True) -> np.ndarray:
    """(n,) bool selection; None means every strand when ``allow_none``.

    An empty selection, a wrong length or a non-boolean array raises :class:`ToolError`.
    """
    if selection is None:
        if allow_none:
            return np.ones(n, dtype=bool)
        raise ToolError(f"{tool}: nothing is selected (select a wisp first)")
    a = np.asarray(selection)
    if a.dtype != bool or a.shape != (n,):
        got = f"{a.dtype} {a.shape}"
        raise ToolError(f"{tool}: the selection must be one true/false per strand ({n}), got {got}")
    if not a.any():
        raise ToolError(f"{tool}: the selection is empty (select a wisp first)")
    return a


def check_rgb(rgb, tool: str, what: str = "colour") -> np.ndarray:
    """(3,) float64 linear RGB with every channel in [0, 1], or :class:`ToolError`."""
    try:
        c = np.asarray(rgb, dtype=np.float64)
    except (TypeError, ValueError):
        raise ToolError(f"{tool}: the {what} must be three numbers r g b in [0, 1]") from None
    if c.shape != (3,):
        raise ToolError(f"{tool}: the {what} must be three numbers r g b in [0, 1], got shape {c.shape}")
    if not (np.isfinite(c).all() and (c >= 0).all() and (c <= 1).all()):
        raise ToolError(f"{tool}: the {what} {c.tolist()} is out of range: each channel must be in [0, 1]")
    return c


def check_number(value, tool: str, what: str, *, positive: bool = True) -> float:
    """A finite float (positive when ``positive``), or :class:`ToolError`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ToolError(f"{tool}: the {what} must be a number, got {value!r}") from None
    if not np.isfinite(v) or (positive and v <= 0):
        kind = "positive finite" if positive else "finite"
        raise ToolError(f"{tool}: the {what} must be a {kind} number, got {v}")
    return v


def push_out_of_bust(points: np.ndarray, bust: Bust | None, movable: np.ndarray | None = None) -> np.ndarray:
    """Points inside the bust (``sdf < 0``) pushed out to :data:`BUST_OFFSET`; the rest unchanged.

    points : (M, 3) float world; movable : (M,) bool, only these may move (None: all);
    bust : None is ``Bust.default()``
    returns : (M, 3) float64
    """
    p = np.array(points, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return p
    bust = bust if bust is not None else Bust.default()
    idx = np.arange(len(p)) if movable is None else np.flatnonzero(movable)
    idx = idx[bust.sdf(p[idx]) < 0.0]
    if idx.size:  # Newton steps on the growth's distance table, then the bust's own projection
        p[idx] = _collider(bust).push(p[idx].T).T
        idx = idx[bust.sdf(p[idx]) < 0.0]
    for _ in range(3):
        if idx.size == 0:
            break
        p[idx] = bust.project_out(p[idx], BUST_OFFSET, iterations=8)
        idx = idx[bust.sdf(p[idx]) < 0.0]
    return p


_COLLIDERS: dict[int, tuple[Bust, Collider]] = {}


def _collider(bust: Bust) -> Collider:
    """The growth's collider of ``bust`` at :data:`BUST_OFFSET` (a few kept)."""
    hit = _COLLIDERS.get(id(bust))
    if hit is None or hit[0] is not bust:
        if len(_COLLIDERS) >= 4:
            _COLLIDERS.clear()
        hit = _COLLIDERS[id(bust)] = (bust, Collider(bust, BUST_OFFSET))
    return hit[1]
