"""Curl strands: waves or helical curls along the selected strands (beyond the paper).

The networks' 64-cell field and a sketch at 128 px carry no curl (docs/MODELS.md, "Curls"), so
curly hair comes out straight; this tool curls it as the user asks.
``curl_strands(strands, radius, period, selection)`` displaces every selected strand about its
own path, as the procedural styles curl their strands (:func:`~hairsketch.strands.styles.groom.
curl_offsets`, the same function):

1. **Resample** each selected strand at equal arc-length spacing of at most ``period / 12``
   (never fewer vertices than it had), so one turn has a dozen vertices or more.
2. **Frame**: a rotation-minimizing frame along it (double reflection), its first normal the
   scalp's outward direction at the root made perpendicular to the strand: neighbouring
   strands' frames agree.
3. **Displace** by ``A(s) (cos(th) u + roundness sin(th) v)``, ``th = 2 pi s / period +
   phase``: roundness 1 a circular helix (ringlets), 0 a planar wave. ``A`` grows in
   smoothly from 0 at ``start`` (arc length from the root) to ``radius`` over one ``period``,
   so the roots stay where they are. Strands whose roots lie in one ``clump`` cell (a grid of
   that size over the scalp) share a phase and a handedness, drawn from ``seed``, plus a
   quarter radian of their own: they curl together, as locks do.
4. **Out of the bust**: displaced vertices inside the bust are pushed out.

The strands keep their order, colours (per-vertex colours are resampled) and widths; the
unselected ones stay bit for bit. Curling makes a strand's path longer but not its reach:
lengthen it after if it should hang as low as before.
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.strands import Strands, splice
from hairsketch.limits import limit, over
from hairsketch.strands.styles.groom import curl_offsets, rmf_frames
from hairsketch.tools.checks import check_hair, check_number, check_selection, push_out_of_bust
from hairsketch.tools.errors import ToolError

__all__ = ["curl_strands", "RADIUS_RANGE", "PERIOD_RANGE"]

#: The curl radius a user may ask for (world units: 0.5 mm to 5 cm).
RADIUS_RANGE = (0.0005, 0.05)
#: The arc length of one turn or wave (world units: 4 mm to 30 cm).
PERIOD_RANGE = (0.004, 0.3)
#: Vertices per turn at least.
PER_TURN = 12
#: Strands are resampled in groups of vertex counts rounded up to this.
_COUNT_STEP = 16


def curl_strands(
    strands: Strands,
    radius: float,
    period: float,
    selection=None,
    *,
    roundness: float = 1.0,
    start: float = 0.02,
    clump: float = 0.012,
    seed: int = 0,
    bust: Bust | None = None,
) -> Strands:
    """The hair with each selected strand curled (module doc).

    strands : the hair; radius, period : world units (:data:`RADIUS_RANGE`, :data:`PERIOD_RANGE`)
    selection : (S,) bool or None (all); roundness : 0 (wave) to 1 (helix)
    start : arc length from the root where the curl begins; clump : the size of the root cells
      that curl together (world units); seed : their phases and handedness
    bust : the bust the strands stay outside of (None: ``Bust.default()``)
    """
    tool = "curl"
    strands = check_hair(strands, tool)
    radius = _in_range(check_number(radius, tool, "radius"), RADIUS_RANGE, "radius")
    period = _in_range(check_number(period, tool, "period"), PERIOD_RANGE, "period")
    roundness = check_number(roundness, tool, "roundness", positive=False)
    if not 0.0 <= roundness <= 1.0:
        raise ToolError(f"curl: roundness must be in [0, 1] (0 a wave, 1 a helix), got {roundness:g}")
    start = check_number(start, tool, "start", positive=False)
    clump = check_number(clump, tool, "clump")
    if start < 0:
        raise ToolError(f"curl: start must be >= 0, got {start:g}")
    sel = check_selection(selection, len(strands), tool) & (strands.counts >= 2) & (strands.lengths > 0)
    idx = np.flatnonzero(sel)
    if idx.size == 0:
        return strands
    phase, hand = _clump_phases(strands.roots[idx].astype(np.float64), clump, int(seed))
    wanted = np.maximum(
        strands.counts[idx], np.ceil(strands.lengths[idx] * PER_TURN / period).astype(np.int64) + 1
    )
    counts = -(-wanted // _COUNT_STEP) * _COUNT_STEP
    total = strands.n_points - int(strands.counts[idx].sum()) + int(counts.sum())
    if total > limit("points"):  # before anything is allocated: a session could not read it back
        raise ToolError(f"curl: {over('points', total, 'the curled hair')}")
    offsets = np.concatenate([[0], np.cumsum(counts)])
    points = np.empty((int(offsets[-1]), 3))
    colors = np.empty((len(points), 3), np.float32) if strands.per_vertex_colors else strands.colors[idx]
    b = bust if bust is not None else Bust.default()
    for n in np.unique(counts):  # strands resampled to one count curl together
        k = np.flatnonzero(counts == n)
        wisp = strands.subset(idx[k]).resampled(int(n))
        rows = (offsets[k][:, None] + np.arange(n)).ravel()
        points[rows] = _curled(wisp, radius, period * hand[k], phase[k], roundness, start, b)
        if strands.per_vertex_colors:
            colors[rows] = wisp.colors
    moved = np.ones(len(points), bool)
    moved[offsets[:-1]] = False  # the roots stay
    points = push_out_of_bust(points, b, moved)
    return splice(strands, idx, Strands(points, offsets, colors, strands.widths[idx]))


def _in_range(value: float, bounds: tuple[float, float], what: str) -> float:
    lo, hi = bounds
    if not lo <= value <= hi:
        raise ToolError(
            f"curl: the {what} must be {lo * 1000:g} to {hi * 1000:g} mm, got {value * 1000:g} mm"
        )
    return value


def _clump_phases(roots: np.ndarray, clump: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(K,) phase (radians) and handedness (+-1) of strands rooted at ``roots`` (K, 3): one draw
    per ``clump`` cell of the roots, a quarter radian of each strand's own."""
    _, cell = np.unique(np.floor(roots / clump).astype(np.int64), axis=0, return_inverse=True)
    cell = cell.ravel()
    rng = np.random.default_rng(seed)
    n = int(cell.max()) + 1
    phase = rng.uniform(0.0, 2.0 * np.pi, n)[cell] + rng.normal(0.0, 0.25, len(cell))
    hand = np.where(rng.random(n) < 0.5, -1.0, 1.0)[cell]
    return phase, hand


def _curled(
    s: Strands, radius: float, period: np.ndarray, phase: np.ndarray, roundness, start, bust
) -> np.ndarray:
    """(C * M, 3) float64: the vertices of ``s`` (C strands of M vertices each) displaced by the
    curl (module doc, steps 2 and 3)."""
    c = len(s)
    m = s.n_points // c
    p = s.points.astype(np.float64).reshape(c, m, 3)
    _, nrm, bi = rmf_frames(p, bust.sdf_gradient(p[:, 0]))  # the scalp's outward direction at the root
    full = np.full(c, 1.0)
    off = curl_offsets(
        nrm, bi, s.arclength.reshape(c, m), radius * full, period, phase, roundness * full, 0.0 * full,
        start * full, np.abs(period),
    )  # fmt: skip
    return (p + off).reshape(-1, 3)
