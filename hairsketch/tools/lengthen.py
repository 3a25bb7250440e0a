"""Lengthen and shorten strands "by scaling" their length (the paper's lengthening tool).

``lengthen_strands(strands, factor)`` makes every selected strand ``factor``
times as long, measured along the strand; the roots and every kept vertex stay
bit for bit.

**Shorten** (``factor < 1``): each strand is cut from the tip at the exact
arclength ``factor * L``: it ends at the point on the segment where that
length is reached (per-vertex colours interpolated there), or at the vertex
itself when the cut falls within :data:`SNAP` of one. A cut point on a chord
that dips into the bust is pushed out to its surface.

**Lengthen** (``factor > 1``): the tip grows by ``(factor - 1) * L`` in steps of
the strand's mean segment length near the tip, continuing the strand's own
direction and curvature. The step rotation ``R`` of the tip is the rotation
that best maps each of the last :data:`TIP_SEGMENTS` segment directions to the
next (Kabsch), so a curl keeps curling (a helix continues as the same helix, a
straight strand stays straight, a wave averages out). A tip that bends sharply at
one or two vertices (:func:`_kinked`: a grown strand's last steps where it met
the field's edge) is no curl: it goes on along its window's mean direction.
Past the shoulders (below :data:`SHOULDER_Y`, ramping in from :data:`GRAVITY_TOP`)
gravity takes over: the whole curl is turned, step by step, so that its mean
direction (the axis of ``R``) hangs down, over a length scale of
:data:`GRAVITY_LENGTH`; it keeps curling about that axis. Above the chin gravity
acts on every tip that is no curl (:data:`GRAVITY_ABOVE`, :data:`CURL_ANGLE`), so
straight hair lengthened on the crown or at the temples falls over the bust
instead of standing out into the air (``benchmarks/bench_lengthen.py``: on the
shipped build of the front bob x1.6, 9.1% -> 2.9% of the extensions' segments
stand off the bust not falling; curls' extensions as curly as before).
A new vertex that falls inside the bust is
pushed out along the distance gradient and its step re-aimed at the same
length, so the extension slides over the bust and its length stays exact. New
vertices take the tip's colour. Extensions are not clipped to the FULL box.

Shortening by ``1 / f`` after lengthening by ``f`` cuts at the old tip: the
original strands come back with their vertex counts and bit-identical points
(the cut lands on the old tip vertex, within :data:`SNAP`).
"""

from __future__ import annotations

import numpy as np

from hairsketch.core.bust import Bust
from hairsketch.core.strands import Strands
from hairsketch.limits import limit, over
from hairsketch.tools.checks import BUST_OFFSET, check_hair, check_number, check_selection, push_out_of_bust
from hairsketch.tools.errors import ToolError

__all__ = ["lengthen_strands", "SNAP", "TIP_SEGMENTS", "SHOULDER_Y", "GRAVITY_TOP", "GRAVITY_LENGTH"]

#: A cut within this arclength (world units) of a vertex ends at that vertex.
SNAP = 1e-6
#: Segments at the tip whose pattern (curl, wave) the extension repeats.
TIP_SEGMENTS = 12
#: Below this height (world y, the top of the shoulders) gravity acts fully on extensions.
SHOULDER_Y = 1.50
#: Gravity ramps in (smoothly) from this height (about the chin) down to ``SHOULDER_Y``.
GRAVITY_TOP = 1.60
#: Gravity's weight above ``GRAVITY_TOP`` on a tip that is no curl (:data:`CURL_ANGLE`; 1 below
#: ``SHOULDER_Y``; a curl's is 0 there, so it keeps curling): straight or gently bending hair
#: lengthened on the crown or at the temples falls too, over the bust that carries it, instead of
#: standing out into the air.
GRAVITY_ABOVE = 1.0
#: A tip window that turns by more than this (degrees) is a curl, which keeps its way above the chin.
CURL_ANGLE = 90.0
#: Arclength (world units) over which an extension past the shoulders turns to hang down.
GRAVITY_LENGTH = 0.015
#: A tip window whose largest turn (degrees) passes this and :data:`KINK_RATIO` times its median
#: turn is a kink, not a curl: its extension does not repeat it (:func:`_kinked`).
KINK_ANGLE = 30.0
KINK_RATIO = 4.0
#: The largest factor; a bigger one is almost surely a typo.
MAX_FACTOR = 20.0


def lengthen_strands(strands: Strands, factor: float, selection=None, *, bust: Bust | None = None) -> Strands:
    """The hair with each selected strand's length scaled by ``factor``.

    strands : the hair; factor : > 0 (1 changes nothing); selection : (S,) bool or None (all)
    bust : the bust the extensions stay outside of (None: ``Bust.default()``)
    """
    tool = "lengthen"
    strands = check_hair(strands, tool)
    factor = check_number(factor, tool, "factor")
    if factor > MAX_FACTOR:
        raise ToolError(f"lengthen: a factor of {factor:g} is too large (at most {MAX_FACTOR:g})")
    sel = check_selection(selection, len(strands), tool) & (strands.counts >= 2) & (strands.lengths > 0)
    if factor == 1.0 or not sel.any():
        return strands
    if factor < 1.0:
        return _shorten(strands, factor, sel, bust)
    return _lengthen(strands, factor, sel, bust)


def _shorten(strands: Strands, factor: float, sel: np.ndarray, bust: Bust | None) -> Strands:
    """Selected strands cut at arclength ``factor * L`` (S,), exactly on the segment.

    A cut point on a segment whose chord dips into the bust is pushed out (the
    strand is then shorter or longer by at most that dip).
    """
    idx = np.flatnonzero(sel)
    target = factor * strands.lengths[idx]
    arc = strands.arclength
    first, last = strands.offsets[idx], strands.offsets[idx + 1] - 1
    big = float(strands.lengths.max()) * 2.0 + 1.0
    key = strands.strand_index * big + arc
    hi = np.searchsorted(key, idx * big + target, side="left")  # first vertex at or past the target
    hi = np.clip(hi, first + 1, last)
    lo = hi - 1
    on_lo = target - arc[lo] <= SNAP
    on_hi = arc[hi] - target <= SNAP
    keep = strands.counts.copy()
    keep[idx] = np.where(on_lo, lo, hi) - first + 1
    out = strands.truncated(keep)  # every kept strand keeps >= 2 vertices (target > 0)
    inner = ~(on_lo | on_hi)
    if not inner.any():
        return out
    seg = arc[hi] - arc[lo]
    t = ((target - arc[lo]) / np.where(seg > 0, seg, 1.0))[inner, None]
    a, b = lo[inner], hi[inner]
    dst = out.offsets[idx[inner] + 1] - 1  # truncated keeps all strands: same strand indices
    p = np.array(out.points)
    pa = strands.points[a].astype(np.float64)
    p[dst] = push_out_of_bust(pa + t * (strands.points[b].astype(np.float64) - pa), bust)
    colors = out.colors
    if strands.per_vertex_colors:
        colors = np.array(colors)
        ca = strands.colors[a].astype(np.float64)
        colors[dst] = ca + t * (strands.colors[b].astype(np.float64) - ca)
    return Strands(p, out.offsets, colors, out.widths)


def _frames(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, 3, 3) orthonormal frames (columns) of consecutive unit tangents a, b (K, 3): b, binormal, ..."""
    n = np.cross(a, b)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    other = np.where(np.abs(b[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    fallback = np.cross(b, other)
    n = np.where(
        norm > 1e-6, n / np.maximum(norm, 1e-12), fallback / np.linalg.norm(fallback, axis=1, keepdims=True)
    )
    return np.stack([b, n, np.cross(b, n)], axis=2)


def _tip_pattern(strands: Strands, idx: np.ndarray):
    """The tip's repeating unit, per strand in ``idx`` (K).

    The last ``P + 1`` segment directions ``u_0 .. u_P`` (``P`` = min(count - 2,
    TIP_SEGMENTS)); ``G`` maps the frame of ``(u_0, u_1)`` to that of
    ``(u_{P-1}, u_P)``, so for a helix ``G`` is the screw turn over ``P - 1``
    steps, and the strand goes on as ``u_{P+1+j} = G u_{2+j}``, then ``G^2``...

    returns : tip (K, 3), unit (K, P_max - 1, 3) the directions u_2 .. u_P,
      period (K,) their count (0: no pattern, go straight along the last
      direction), G (K, 3, 3), last (K, 3) last direction, step (K,) mean length
    """
    counts = strands.counts[idx]
    big_p = int(min(TIP_SEGMENTS, max(int(counts.max()) - 2, 1)))
    period_p = np.clip(counts - 2, 1, big_p)  # P per strand
    end = strands.offsets[idx + 1] - 1
    j = np.arange(big_p + 2)  # vertices end - P - 1 .. end, padded at the front
    rows = end[:, None] - (period_p[:, None] + 1) + j[None, :]
    rows = np.clip(rows, strands.offsets[idx][:, None], end[:, None])
    pts = strands.points[rows].astype(np.float64)
    seg = np.diff(pts, axis=1)  # (K, P_max + 1, 3): u_0 .. u_P for each strand's own P (padded at the end)
    length = np.linalg.norm(seg, axis=2)
    ok = (np.arange(big_p + 1)[None, :] <= period_p[:, None]) & (length > 0)
    u = seg / np.maximum(length, 1e-15)[..., None]
    k = np.arange(len(idx))
    last = u[k, period_p]
    g = _frames(u[k, period_p - 1], last) @ np.swapaxes(_frames(u[:, 0], u[:, 1]), 1, 2)
    unit = u[:, 2:] if big_p >= 2 else np.zeros((len(idx), 1, 3))  # (K, max(P_max - 1, 1), 3)
    whole = ok.all(axis=1, where=np.arange(big_p + 1)[None, :] <= period_p[:, None])
    kinked = _kinked(u, ok)
    period = np.where((period_p >= 2) & whole & ~kinked, period_p - 1, 0)
    step = np.where(ok, length, 0.0).sum(1) / np.maximum(ok.sum(1), 1)
    # a kinked tip goes on along the window's mean direction, not along its last, bent segment
    mean = (u * ok[..., None]).sum(1)
    norm = np.linalg.norm(mean, axis=1, keepdims=True)
    last = np.where(kinked[:, None] & (norm > 1e-9), mean / np.maximum(norm, 1e-12), last)
    return pts[k, period_p + 1], unit, period, g, last, step


def _kinked(u: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """(K,) bool: the tip window's directions u (K, P + 1, 3) (valid where ``ok``) turn sharply at
    one or two vertices rather than steadily: the largest turn is above :data:`KINK_ANGLE` and
    :data:`KINK_RATIO` times the median one. A curl or a wave turns steadily (a helix: every turn
    alike); a grown strand's last steps can bend where it met the field's edge or the bust, and
    repeating that bend spirals the extension off into the air."""
    both = ok[:, 1:] & ok[:, :-1]
    cos = np.clip((u[:, 1:] * u[:, :-1]).sum(2), -1.0, 1.0)
    turn = np.where(both, np.degrees(np.arccos(cos)), np.nan)
    has = both.sum(1) >= 3
    big = np.nanmax(np.where(has[:, None], turn, 0.0), axis=1)
    med = np.nanmedian(np.where(has[:, None], turn, 0.0), axis=1)
    return has & (big > KINK_ANGLE) & (big > KINK_RATIO * med)


def _rotation_power(g: np.ndarray, power: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``g^power v``: rotations g (K, 3, 3) to integer powers (K, n), applied to vectors v (3, K, n)."""
    axis, angle = _axis_angle(g)
    phi = angle[:, None] * power
    a = axis.T[:, :, None]  # (3, K, 1)
    cos, sin = np.cos(phi), np.sin(phi)
    return v * cos + _cross(a, v) * sin + a * (_dot(a, v) * (1.0 - cos))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of vectors stored component first, (3, ...) (contiguous per component)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products of (3, ...) vectors: (...)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _rotate_between(v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Vectors v (3, ...) turned by the rotations taking unit a to unit b (3, ...) (Rodrigues)."""
    w = _cross(a, b)
    wv = _cross(w, v)
    return v + wv + _cross(w, wv) / np.maximum(1.0 + _dot(a, b), 1e-9)


def _lengthen(strands: Strands, factor: float, sel: np.ndarray, bust: Bust | None) -> Strands:
    idx = np.flatnonzero(sel)
    extra = (factor - 1.0) * strands.lengths[idx]
    tip, unit, period, g, last, step = _tip_pattern(strands, idx)
    step = np.maximum(step, 1e-6)
    # n steps of ``step``, the last one between 0.3 and 1.3 steps long, summing to ``extra`` exactly
    n = np.maximum(np.floor(extra / step + 0.7).astype(np.int64), 1)
    total = strands.n_points + int(n.sum())
    if total > limit("points"):  # before the extensions are allocated: a session could not read it back
        raise ToolError(f"lengthen: {over('points', total, 'the lengthened hair')}")
    h = np.repeat(step[:, None], int(n.max()), axis=1)
    k = np.arange(h.shape[1])[None, :]
    h[k >= (n - 1)[:, None]] = 0.0
    h[np.arange(len(n)), n - 1] = extra - step * (n - 1)
    live = k < n[:, None]
    # the tip's pattern repeated: step k is G^(r + 1) u_(2 + j), k = r * period + j (vectors (3, K, n))
    per = np.maximum(period, 1)[:, None]
    rep, j = k // per, k % per
    has = (period > 0)[:, None]
    base = np.where(has, np.moveaxis(unit, 2, 0)[:, np.arange(len(idx))[:, None], j], last.T[:, :, None])
    power = np.where(has, rep + 1.0, 0.0)
    c = _rotation_power(g, power, base)
    # the mean direction each repetition advances along (a helix: its axis; a wave: its chord)
    chord = (unit * (np.arange(unit.shape[1])[None, :] < period[:, None])[..., None]).sum(1)
    chord = np.where((np.linalg.norm(chord, axis=1) > 1e-9)[:, None], chord, last)
    chord /= np.linalg.norm(chord, axis=1, keepdims=True)
    m0 = _rotation_power(g, power, np.broadcast_to(chord.T[:, :, None], c.shape))
    t0 = tip.T[:, :, None]
    x = t0 + np.cumsum(h * c, axis=2)
    down = np.array([0.0, -1.0, 0.0])[:, None, None]
    curl = (period > 0) & (_axis_angle(g)[1] > np.radians(CURL_ANGLE))
    floor = np.where(curl, 0.0, GRAVITY_ABOVE)[:, None]  # a curl above the chin keeps its way
    for _ in range(2):  # gravity from the heights of the path so far (a fixed-point pass)
        y_before = np.concatenate([t0[1], x[1, :, :-1]], axis=1)
        w = np.clip((GRAVITY_TOP - y_before) / (GRAVITY_TOP - SHOULDER_Y), floor, 1.0)
        droop = np.cumsum(w * w * (3.0 - 2.0 * w) * h / GRAVITY_LENGTH, axis=1)
        mean = m0 + droop * down
        mean /= np.sqrt(_dot(mean, mean))
        x = t0 + np.cumsum(h * _rotate_between(c, m0, mean), axis=2)
    x = np.ascontiguousarray(np.moveaxis(x, 0, 2))
    x = _slide_outside(tip, x, h, live, bust if bust is not None else Bust.default())
    return _append(strands, idx, x, n)


def _axis_angle(rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit axes (K, 3) and angles (K,) of rotations (K, 3, 3); any axis where the angle is 0."""
    axis = np.stack(
        [rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0], rot[:, 1, 0] - rot[:, 0, 1]], 1
    )
    norm = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.where(norm > 1e-12, axis / np.maximum(norm, 1e-12), [1.0, 0.0, 0.0])
    angle = np.arccos(np.clip((np.trace(rot, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    return axis, angle


def _slide_outside(tip: np.ndarray, x: np.ndarray, h: np.ndarray, live: np.ndarray, bust: Bust) -> np.ndarray:
    """Extensions (K, n, 3) that enter the bust, redone step by step so that they slide over it.

    Only strands with a vertex inside are redone: from their tip, each step of
    length ``h`` (K, n) follows its planned direction; a vertex that lands inside
    is pushed out and its step re-aimed at the same length, and the rest of the
    extension goes on from there (what a last push shortens is added to the next
    step). Nothing is checked where the distance bound says the bust is far.
    """
    dist = np.cumsum(h, axis=1)
    clear = bust.sdf(tip)[:, None] - dist  # a lower bound of the distance to the bust (1-Lipschitz)
    check = live & (clear < 2.0 * BUST_OFFSET)
    rows = np.flatnonzero(check.ravel())
    if rows.size == 0:
        return x
    inside = np.zeros(check.size, dtype=bool)
    inside[rows] = bust.sdf(x.reshape(-1, 3)[rows]) < 0.0
    hit = np.flatnonzero(inside.reshape(check.shape).any(axis=1))
    if hit.size == 0:
        return x
    first = np.argmax(inside.reshape(check.shape)[hit], axis=1)  # the first vertex inside
    prev = np.concatenate([tip[:, None, :], x[:, :-1]], axis=1)
    plan = x - prev
    plan /= np.maximum(np.linalg.norm(plan, axis=2, keepdims=True), 1e-15)
    p = prev[hit, first].copy()
    owed = np.zeros(hit.size)
    out = x.copy()
    for i in range(int(first.min()), x.shape[1]):
        on = np.flatnonzero(live[hit, i] & (first <= i))
        if on.size == 0:
            break
        rows = hit[on]
        step = h[rows, i] + owed[on]
        q = p[on] + step[:, None] * plan[rows, i]
        pushed = push_out_of_bust(q, bust)
        moved = np.any(pushed != q, axis=1)
        if moved.any():
            d = pushed[moved] - p[on[moved]]
            q[moved] = p[on[moved]] + step[moved, None] * d / np.maximum(
                np.linalg.norm(d, axis=1, keepdims=True), 1e-15
            )
            q[moved] = push_out_of_bust(q[moved], bust)
        owed[on] = step - np.linalg.norm(q - p[on], axis=1)
        p[on] = q
        out[rows, i] = q
    return out


def _append(strands: Strands, idx: np.ndarray, new: np.ndarray, n_new: np.ndarray) -> Strands:
    """``strands`` with ``new[k, :n_new[k]]`` (K, n, 3) appended to strand ``idx[k]``."""
    add = np.zeros(len(strands), dtype=np.int64)
    add[idx] = n_new
    counts = strands.counts + add
    offsets = np.concatenate([[0], np.cumsum(counts)])
    points = np.empty((int(offsets[-1]), 3), np.float32)
    within = np.arange(strands.n_points) - np.repeat(strands.offsets[:-1], strands.counts)
    old_rows = np.repeat(offsets[:-1], strands.counts) + within
    points[old_rows] = strands.points
    k = np.repeat(np.arange(len(idx)), n_new)
    j = np.arange(k.size) - np.repeat(np.cumsum(n_new) - n_new, n_new)
    new_rows = offsets[idx[k]] + strands.counts[idx[k]] + j
    points[new_rows] = new[k, j].astype(np.float32)
    colors = strands.colors
    if strands.per_vertex_colors:
        colors = np.empty((len(points), 3), np.float32)
        colors[old_rows] = strands.colors
        colors[new_rows] = strands.colors[strands.offsets[idx[k] + 1] - 1]
    return Strands(points, offsets, colors, strands.widths)
