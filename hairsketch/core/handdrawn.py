"""Sketches like a person's: few wobbly strokes over part of the hair, and a rough lasso.

:func:`trace_sketch` gives the dense, regular sketches of the paper (8-40
evenly spaced strokes over the whole mask). A hobbyist draws differently;
:func:`hand_sketch` imitates that from the same dense orientation map:

1. **Coverage.** The strokes go over a fraction ``c`` (30-100 %) of the mask:
   the ``c`` of its pixels nearest a random mask pixel (one connected patch).
2. **Interior strokes.** Twice as many strokes as wanted are traced in that
   patch (:func:`trace_sketch`), then a random subset of them is kept, not
   the evenly spread first ones, so the spacing is uneven; each is cut to a
   random 55-100 % of its length.
3. **Outline strokes.** Some strokes (0-35 %) run along the mask's outline,
   where the outline follows the hair (within 30 degrees of the map), root to
   tip as the map points, as people draw the hair's silhouette.
4. **Wobble.** Every stroke is displaced sideways by low-frequency noise: a
   sum of three sines of wavelength 40-120 px, at most ``jitter`` px
   (0.5-2 px) away from where it was traced.
5. **Off the mask.** Sometimes (``off_mask``) one stroke overshoots its tip by
   6-20 px straight on, leaving the mask; its index is reported.
6. **Lasso.** The outline, simplified to 10-30 points (Douglas-Peucker by
   count, so corners stay), a little off the true outline (0-2 px),
   overshooting its start by 1-3 points and now and then crossing itself; its mask is the *union of its loops*
   (:func:`~hairsketch.core.sketch.fill_polygons`), never an even-odd fill.

A sketch is ``"hand"`` when its coverage is at least ``partial_below`` and
``"partial"`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from hairsketch.core.frame import world_to_pixel_dirs
from hairsketch.core.sketch import fill_polygons
from hairsketch.core.trace import TraceConfig, trace_sketch

__all__ = ["HandConfig", "HandSketch", "SKETCH_KINDS", "hand_sketch", "mask_outlines", "lasso_from_mask"]

#: The kinds of sketch a training sample can hold.
SKETCH_KINDS = ("traced", "hand", "partial")


@dataclass(frozen=True)
class HandConfig:
    """Ranges of a hand-drawn-like sketch (pixels of the map)."""

    strokes: tuple[int, int] = (3, 12)
    jitter: tuple[float, float] = (0.5, 2.0)
    """Peak sideways wobble of a stroke, px."""
    wavelength: tuple[float, float] = (40.0, 120.0)
    """Wavelengths of the wobble, px (low frequency: the stroke keeps its direction)."""
    coverage: tuple[float, float] = (0.3, 1.0)
    """Fraction of the mask the strokes go over."""
    outline_share: tuple[float, float] = (0.0, 0.35)
    """Fraction of the strokes drawn along the outline."""
    keep_length: tuple[float, float] = (0.55, 1.0)
    """Fraction of a traced stroke that is drawn."""
    off_mask: float = 0.25
    """Chance that one stroke overshoots off the mask."""
    lasso_points: tuple[int, int] = (10, 30)
    lasso_jitter: float = 2.0
    """Most a lasso point lies off the true outline, px."""
    overshoot: tuple[int, int] = (1, 3)
    """Points the lasso runs on past its start."""
    crossing: float = 0.3
    """Chance that the lasso crosses itself (two neighbouring points swapped)."""
    partial_below: float = 0.6
    """Coverage under which the sketch is ``"partial"``."""


@dataclass(frozen=True)
class HandSketch:
    """A synthesized sketch: strokes (root to tip), its lasso and the lasso's mask."""

    strokes: tuple[np.ndarray, ...]
    """(m, 2) float64 pixel (u, v) polylines."""
    lasso: tuple[np.ndarray, ...]
    """(k, 2) float64 lasso polygons (self-crossing, overshooting)."""
    mask: np.ndarray
    """(H, W) bool, :func:`fill_polygons` of the lasso."""
    kind: str
    coverage: float
    off_mask: tuple[int, ...]
    """Indices of strokes that deliberately leave the mask."""
    outline: tuple[int, ...]
    """Indices of strokes drawn along the outline."""


def hand_sketch(
    orientation: np.ndarray, mask: np.ndarray, rng: np.random.Generator | int | None = None,
    config: HandConfig = HandConfig(),
) -> HandSketch:  # fmt: skip
    """A hand-drawn-like sketch of a dense orientation map (see the module docstring).

    orientation : (2, H, W) float world (x right, y up) directions; mask : (H, W) bool
    rng : a Generator or a seed (the only source of randomness)
    """
    rng = np.random.default_rng(rng)
    o = np.nan_to_num(np.asarray(orientation, np.float64))
    m = np.asarray(mask, bool) & (np.hypot(o[0], o[1]) > 1e-6)
    cfg = config
    lasso = tuple(lasso_from_mask(np.asarray(mask, bool), rng, cfg))
    lasso_mask = fill_polygons(lasso, m.shape)
    if not m.any():
        return HandSketch((), lasso, lasso_mask, "hand", 0.0, (), ())
    n = int(rng.integers(cfg.strokes[0], cfg.strokes[1] + 1))
    cov = float(rng.uniform(*cfg.coverage))
    patch = _patch(m, cov, rng)
    n_out = int(np.round(n * rng.uniform(*cfg.outline_share)))
    outline = _outline_strokes(o, m, patch, n_out, rng)
    inner = _inner_strokes(o, patch, n - len(outline), rng, cfg)
    strokes = [_wobble(s, rng, cfg) for s in inner + outline]
    kinds = [0] * len(inner) + [1] * len(outline)
    off: list[int] = []
    if strokes and rng.random() < cfg.off_mask:
        i = int(rng.integers(len(strokes)))
        strokes[i] = _overshoot(strokes[i], rng)
        off.append(i)
    order = rng.permutation(len(strokes))
    strokes = [strokes[i] for i in order]
    pos = {int(j): k for k, j in enumerate(order)}
    kind = "hand" if cov >= cfg.partial_below else "partial"
    return HandSketch(
        tuple(strokes),
        lasso,
        lasso_mask,
        kind,
        cov,
        tuple(sorted(pos[i] for i in off)),
        tuple(sorted(pos[i] for i, k in enumerate(kinds) if k == 1)),
    )


# -- coverage and strokes -----------------------------------------------------------
def _patch(mask: np.ndarray, coverage: float, rng) -> np.ndarray:
    """The ``coverage`` of the mask's pixels nearest a random mask pixel."""
    r, c = np.nonzero(mask)
    if coverage >= 0.999:
        return mask.copy()
    k = int(rng.integers(len(r)))
    d = np.hypot(r - r[k], c - c[k])
    keep = np.argsort(d, kind="stable")[: max(int(np.ceil(coverage * len(r))), 1)]
    out = np.zeros_like(mask)
    out[r[keep], c[keep]] = True
    return out


def _inner_strokes(o, patch, n: int, rng, cfg: HandConfig) -> list[np.ndarray]:
    if n <= 0 or not patch.any():
        return []
    traced = trace_sketch(o, patch, rng, TraceConfig(n_strokes=2 * n, min_length=8.0))
    if not traced:
        return []
    pick = rng.choice(len(traced), size=min(n, len(traced)), replace=False)
    out = []
    for i in np.sort(pick):
        s = traced[i]
        keep = max(int(round(len(s) * rng.uniform(*cfg.keep_length))), 2)
        start = int(rng.integers(0, len(s) - keep + 1))
        out.append(s[start : start + keep])
    return out


def _outline_strokes(
    o, mask, patch, n: int, rng, agree: float = np.cos(np.radians(30.0))
) -> list[np.ndarray]:
    """Up to ``n`` runs of the outline inside the patch that follow the map, root to tip."""
    if n <= 0:
        return []
    near = ndimage.distance_transform_edt(~mask, return_distances=False, return_indices=True)
    runs = []
    for loop in mask_outlines(mask):
        if len(loop) < 8:
            continue
        t = np.roll(loop, -1, axis=0) - np.roll(loop, 1, axis=0)
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
        r = np.clip(np.floor(loop[:, 1]).astype(int), 0, mask.shape[0] - 1)
        c = np.clip(np.floor(loop[:, 0]).astype(int), 0, mask.shape[1] - 1)
        rr, cc = near[0][r, c], near[1][r, c]
        d = world_to_pixel_dirs(np.stack([o[0][rr, cc], o[1][rr, cc]], axis=-1))
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        dot = np.sum(d * t, axis=1)
        ok = (np.abs(dot) >= agree) & patch[rr, cc]
        for a, b in _runs(ok):
            if b - a >= 10:
                seg = loop[a:b]
                if np.mean(dot[a:b]) < 0:
                    seg = seg[::-1]
                runs.append(seg)
    if not runs:
        return []
    pick = rng.choice(len(runs), size=min(n, len(runs)), replace=False)
    out = []
    for i in pick:
        s = runs[i]
        if len(s) > 60:  # a person draws a piece of the outline at a time
            a = int(rng.integers(0, len(s) - 40))
            s = s[a : a + int(rng.integers(40, 61))]
        out.append(_resample(s, 1.0))
    return out


def _runs(ok: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the True runs of a 1-D bool array."""
    d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _resample(s: np.ndarray, step: float) -> np.ndarray:
    """A polyline (m, 2) resampled at about ``step`` px along its arc."""
    s = np.asarray(s, np.float64)
    seg = np.linalg.norm(np.diff(s, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    if arc[-1] <= 0:
        return s[:1].repeat(2, 0)
    t = np.linspace(0.0, arc[-1], max(int(np.ceil(arc[-1] / step)) + 1, 2))
    return np.stack([np.interp(t, arc, s[:, 0]), np.interp(t, arc, s[:, 1])], axis=1)


def _wobble(s: np.ndarray, rng, cfg: HandConfig) -> np.ndarray:
    """Sideways low-frequency noise, at most ``jitter`` px, on a stroke resampled every 2 px."""
    p = _resample(s, 2.0)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = np.gradient(p, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
    normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
    lam = rng.uniform(*cfg.wavelength, size=3)
    ph = rng.uniform(0, 2 * np.pi, size=3)
    w = np.sin(2 * np.pi * arc[:, None] / lam + ph).sum(1)
    w = w / max(np.abs(w).max(), 1e-9) * rng.uniform(*cfg.jitter)
    return p + w[:, None] * normal


def _overshoot(s: np.ndarray, rng) -> np.ndarray:
    """The stroke run on straight past its tip by 6-20 px."""
    d = s[-1] - s[max(len(s) - 4, 0)]
    d = d / max(np.linalg.norm(d), 1e-9)
    extra = rng.uniform(6.0, 20.0)
    tail = s[-1] + np.linspace(0.0, extra, int(np.ceil(extra / 2.0)) + 1)[1:, None] * d
    return np.concatenate([s, tail])


# -- outlines and lassos --------------------------------------------------------------
def mask_outlines(mask: np.ndarray) -> list[np.ndarray]:
    """The mask's outlines as closed loops through the midpoints between inside and outside pixels.

    mask : (H, W) bool; returns : list of (k, 2) float64 pixel (u, v) loops, the
    longest first (marching squares on pixel centres; saddles split)
    """
    m = np.pad(np.asarray(mask, bool), 1)
    a, b = m[:-1, :-1], m[:-1, 1:]
    c, d = m[1:, 1:], m[1:, :-1]  # the 2x2 square's corners: top-left, top-right, bottom-right, bottom-left
    case = a * 1 + b * 2 + c * 4 + d * 8
    # edge midpoints of square (r, q): top, right, bottom, left, in padded centre coordinates
    table = {
        1: [(3, 0)], 2: [(0, 1)], 3: [(3, 1)], 4: [(1, 2)], 5: [(3, 0), (1, 2)], 6: [(0, 2)], 7: [(3, 2)],
        8: [(2, 3)], 9: [(2, 0)], 10: [(0, 1), (2, 3)], 11: [(2, 1)], 12: [(1, 3)], 13: [(1, 0)],
        14: [(0, 3)],
    }  # fmt: skip
    nxt: dict = {}
    for k, pairs in table.items():
        rs, qs = np.nonzero(case == k)
        for e0, e1 in pairs:
            for r, q in zip(rs.tolist(), qs.tolist(), strict=True):
                nxt[_edge_key(r, q, e0)] = _edge_key(r, q, e1)
    loops = []
    seen = set()
    for start in list(nxt):
        if start in seen:
            continue
        loop, k = [], start
        while k not in seen and k in nxt:
            seen.add(k)
            loop.append(k)
            k = nxt[k]
        if len(loop) >= 3:
            # keys are doubled padded centre coordinates; pixel centre (r, q) of the
            # unpadded mask is at u = q + 0.5, v = r + 0.5
            pts = np.asarray(loop, np.float64)[:, ::-1] / 2.0 - 1.0 + 0.5
            loops.append(pts)
    loops.sort(key=len, reverse=True)
    return loops


def _edge_key(r: int, q: int, e: int) -> tuple[int, int]:
    """Doubled (row, col) of the midpoint of edge ``e`` of the square with top-left centre (r, q)."""
    return {
        0: (2 * r, 2 * q + 1),
        1: (2 * r + 1, 2 * q + 2),
        2: (2 * r + 2, 2 * q + 1),
        3: (2 * r + 1, 2 * q),
    }[e]


def lasso_from_mask(mask: np.ndarray, rng, config: HandConfig = HandConfig()) -> list[np.ndarray]:
    """Rough lassos around the mask's big parts: 10-30 points, overshooting, sometimes crossing.

    returns : list of (k, 2) float64 polygons (one per outline at least a fifth as long as
        the longest, holes left out: a person lassos the outside)
    """
    rng = np.random.default_rng(rng)
    loops = mask_outlines(mask)
    if not loops:
        return []
    out = []
    for loop in loops:
        if len(loop) < max(0.2 * len(loops[0]), 8) or _signed_area(loop) * _signed_area(loops[0]) < 0:
            continue
        k = int(rng.integers(config.lasso_points[0], config.lasso_points[1] + 1))
        k = min(k, len(loop))
        start = int(rng.integers(len(loop)))
        ring = np.roll(loop, -start, axis=0)
        idx = _simplify(ring, k)
        p = ring[idx] + rng.normal(0.0, config.lasso_jitter / 2.0, size=(k, 2)).clip(
            -config.lasso_jitter, config.lasso_jitter
        )
        if rng.random() < config.crossing and k >= 6:
            j = int(rng.integers(1, k - 2))
            p[[j, j + 1]] = p[[j + 1, j]]
        extra = int(rng.integers(config.overshoot[0], config.overshoot[1] + 1))
        over = p[1 : 1 + extra] + rng.normal(0.0, 1.0, size=(min(extra, k - 1), 2))
        out.append(np.concatenate([p, over]))
    return out


def _simplify(ring: np.ndarray, k: int) -> np.ndarray:
    """Indices (k,) into the closed outline ``ring`` (n, 2) of a k-point simplification, in order.

    Douglas-Peucker by count: start from the first point and the one farthest
    from it, then add the outline point farthest from the simplified polygon's
    edge between its neighbours until there are ``k``, so corners and the
    narrow parts of the hair are kept as a person's lasso keeps them.
    """
    n = len(ring)
    far = int(np.argmax(np.linalg.norm(ring - ring[0], axis=1)))
    keep = sorted({0, far})
    while len(keep) < min(k, n):
        best, gain = -1, -1.0
        for a, b in zip(keep, keep[1:] + [keep[0] + n], strict=True):
            j = np.arange(a + 1, b) % n
            if j.size == 0:
                continue
            p, q = ring[a % n], ring[b % n]
            d = q - p
            L = max(np.hypot(*d), 1e-9)
            dist = np.abs(d[0] * (ring[j, 1] - p[1]) - d[1] * (ring[j, 0] - p[0])) / L
            i = int(np.argmax(dist))
            if dist[i] > gain:
                best, gain = int(j[i]), float(dist[i])
        if best < 0:
            break
        keep = sorted(set(keep) | {best})
    return np.asarray(keep, np.int64)


def _signed_area(p: np.ndarray) -> float:
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
