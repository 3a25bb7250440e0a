"""Scissor cut: strands crossed by a 2D stroke are cut at their first crossing from the root.

The stroke is a polyline in the sketch.json pixel frame of a view
(``project.py``). Each strand is projected into that image; every crossing of
one of its segments with a stroke segment is found exactly (the 2 x 2 solve of
the two segments' parameters, both in ``[0, 1]``), and the strand is cut at the
crossing nearest its root: it keeps its vertices up to the crossed segment's
start and ends at the crossing point, lifted back to 3D on the segment
(orthographic: the same parameter ``t`` in 2D and 3D). The rest, no longer
connected to the root, is dropped. Roots never move; a strand left with fewer
than 2 vertices is removed (a stroke over a root).

``front_only`` cuts only where the strand is in the front layer of the hair at
the crossing: its depth there is within ``layer`` of the nearest hair in a
one-pixel depth buffer of the hair around the crossings (every segment
sampled at most a pixel apart, then the 3 x 3 maximum), and it is not behind the bust
(``Bust.front_z``, the existing z-buffer). Hidden strands are kept, as with
scissors that only reach the outer layer.

Candidate segments are found on a grid of ``CELL``-pixel cells: a segment
whose two ends lie in the same or neighbouring cells and that meets the stroke
has both ends within three cells of a stroke sample's cell, so only those are
tested exactly, with every longer segment.

A cut is recorded compactly (:class:`CutResult`): the vertices kept per strand
and, for the strands that end at a crossing, the crossed segment's parameter;
:func:`apply_cut` rebuilds the hair from them exactly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage

from hairsketch.core.frame import FULL, View
from hairsketch.core.strands import Strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import check_image_size, project_points

__all__ = ["CutResult", "FRONT_LAYER", "cut_strands", "apply_cut", "stroke_crossings", "check_polyline"]

#: Side of the cells candidate segments are found on, in pixels.
CELL = 8.0
#: A cut point nearer than this (world units) to its segment's start is that vertex (float32 noise).
MIN_PIECE = 1e-6
#: Depth below the nearest hair (world units, eight FULL cells, a few cm) still counted as the front layer.
FRONT_LAYER = 8 * FULL.cell
#: Hair this far under the bust's z-buffer sample (two cells) still counts as in front of the bust.
BUST_SLACK = 2 * FULL.cell


class CutResult(NamedTuple):
    """The cut hair and how to rebuild it from the input.

    strands : the hair after the cut
    n_cut : strands that were cut (including those removed)
    n_removed : strands removed (fewer than 2 vertices left)
    keep : (S,) int64 vertices of each input strand kept before any end point
    cut_index : (C,) int64 input strands that end at a new point
    cut_t : (C,) float64 parameter in (0, 1] of that point on the segment
        ``keep - 1 -> keep`` of the input strand
    """

    strands: Strands
    n_cut: int
    n_removed: int
    keep: np.ndarray
    cut_index: np.ndarray
    cut_t: np.ndarray


def check_polyline(points, tool: str, what: str = "stroke", min_points: int = 2) -> np.ndarray:
    """(K, 2) float64 finite polyline with at least ``min_points`` points, or :class:`ToolError`."""
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise ToolError(f"{tool}: the {what} must be a list of [x, y] pixel points") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise ToolError(f"{tool}: the {what} must be a list of [x, y] pixel points, got shape {p.shape}")
    if len(p) < min_points:
        raise ToolError(f"{tool}: the {what} needs at least {min_points} points, got {len(p)}")
    if not np.isfinite(p).all():
        raise ToolError(f"{tool}: the {what} has a point that is not a finite number")
    return p


def stroke_crossings(xy: np.ndarray, segment_mask: np.ndarray, stroke: np.ndarray):
    """Every crossing of the projected strand segments with the stroke.

    xy : (N, 2) float64 projected vertices; segment ``k`` is ``xy[k] -> xy[k + 1]``
    segment_mask : (N - 1,) bool, the segments inside a strand
    stroke : (K, 2) float64 polyline
    returns : (seg (P,) int64 segment index, t (P,) float64 its parameter in [0, 1],
      s (P,) int64 the stroke segment)
    """
    return _crossings(xy, segment_mask, stroke)[:3]


def _crossings(xy: np.ndarray, segment_mask: np.ndarray, stroke: np.ndarray):
    """:func:`stroke_crossings` plus the candidate segments (every segment with a point within
    a cell of the stroke, and every long one)."""
    # cells of CELL px: every point Y of a segment whose ends lie in the same or neighbouring cells
    # is within one cell (per axis) of both ends' cells; a stroke point X is within a quarter cell of
    # a stroke sample. So a segment meeting the stroke, or passing within a cell of it (the depth
    # buffer of the front layer needs those), has both ends in the samples' cells dilated by 3.
    samples = _densify(stroke, 0.25 * CELL)
    lo = np.floor(samples.min(axis=0) / CELL).astype(np.int64) - 4
    sc = np.floor(samples / CELL).astype(np.int64) - lo
    shape = sc.max(axis=0) + 5
    grid = np.zeros(tuple(shape), dtype=bool)
    grid[sc[:, 0], sc[:, 1]] = True
    grid = ndimage.binary_dilation(grid, np.ones((7, 7), bool))
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = False  # the border: everything off the grid
    ci = np.floor(xy * (1.0 / CELL)).astype(np.int32) - lo.astype(np.int32)
    cx = np.clip(ci[:, 0], 0, shape[0] - 1)
    cy = np.clip(ci[:, 1], 0, shape[1] - 1)
    near = grid[cx, cy]
    step = np.abs(np.diff(ci, axis=0))
    long_ = (step[:, 0] > 1) | (step[:, 1] > 1)
    cand = np.flatnonzero(segment_mask & ((near[:-1] & near[1:]) | long_))
    a0, d = xy[cand], xy[cand + 1] - xy[cand]
    b0, b1 = stroke[:-1], stroke[1:]
    segs, ts, ss = [], [], []
    chunk = max(1, 2_000_000 // max(len(b0), 1))
    for i in range(0, len(cand), chunk):
        seg, t, s = _intersect(a0[i : i + chunk], d[i : i + chunk], b0, b1 - b0)
        segs.append(cand[i : i + chunk][seg])
        ts.append(t)
        ss.append(s)
    if not segs:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), cand
    return np.concatenate(segs), np.concatenate(ts), np.concatenate(ss), cand


def _distinct(poly: np.ndarray) -> np.ndarray:
    """The polyline without points closer than 1e-6 px to the previous kept one."""
    keep = [0]
    for i in range(1, len(poly)):
        if np.linalg.norm(poly[i] - poly[keep[-1]]) > 1e-6:
            keep.append(i)
    return poly[keep]


def _intersect(p, r, q, s):
    """Pairwise crossings of segments ``p + t r`` (P, 2) and ``q + u s`` (Q, 2), t, u in [0, 1].

    returns : (i (M,) index into p, t (M,), j (M,) index into q); parallel pairs never cross
    """
    rxs = r[:, None, 0] * s[None, :, 1] - r[:, None, 1] * s[None, :, 0]  # (P, Q)
    qp = q[None, :, :] - p[:, None, :]
    with np.errstate(all="ignore"):  # parallel pairs divide by 0; they are dropped below
        t = (qp[..., 0] * s[None, :, 1] - qp[..., 1] * s[None, :, 0]) / rxs
        u = (qp[..., 0] * r[:, None, 1] - qp[..., 1] * r[:, None, 0]) / rxs
    ok = (rxs != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    i, j = np.nonzero(ok)
    return i, t[i, j], j


def _densify(poly: np.ndarray, step: float) -> np.ndarray:
    """The polyline's points plus samples at most ``step`` apart along each segment."""
    out = [poly[:1]]
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


def _front_layer(view, image_size, xy, depth, seg, t, layer, near):
    """(P,) bool: the crossing points are in the hair's front layer and not behind the bust.

    near : the segments that may cover a pixel next to a crossing (the crossing candidates)
    """
    from hairsketch.core.bust import Bust

    pz = depth[seg] + t * (depth[seg + 1] - depth[seg])
    pxy = xy[seg] + t[:, None] * (xy[seg + 1] - xy[seg])
    # the hair's depth buffer on whole pixels around the crossings: samples at most a pixel apart on
    # each segment, so the 3 x 3 maximum covers every pixel a segment passes through
    lo = np.floor(pxy.min(axis=0)) - 3
    hi = np.ceil(pxy.max(axis=0)) + 3
    a0, a1 = xy[near], xy[near + 1]
    box = np.all(np.minimum(a0, a1) <= hi, axis=1) & np.all(np.maximum(a0, a1) >= lo, axis=1)
    k, a0, a1 = near[box], a0[box], a1[box]
    n = np.ceil(np.linalg.norm(a1 - a0, axis=1)).astype(np.int64) + 1  # samples at most 1 px apart
    sk = np.repeat(k, n)
    f = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(np.maximum(n - 1, 1), n)
    sxy = xy[sk] + f[:, None] * (xy[sk + 1] - xy[sk])
    sz = depth[sk] + f * (depth[sk + 1] - depth[sk])
    w, h = (hi - lo).astype(np.int64) + 1
    c = np.floor(sxy - lo).astype(np.int64)
    ok = (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)
    zbuf = np.full(h * w, -np.inf)
    np.maximum.at(zbuf, c[ok, 1] * w + c[ok, 0], sz[ok])
    zbuf = ndimage.maximum_filter(zbuf.reshape(h, w), size=3, mode="nearest")
    pc = np.clip(np.floor(pxy - lo).astype(np.int64), 0, [w - 1, h - 1])
    front = pz >= zbuf[pc[:, 1], pc[:, 0]] - layer
    # the bust's own z-buffer (128 pixels over the same extent); hair lying on the skin may sit a
    # little under the z-buffer's sample of a sloped surface
    bz = Bust.default().front_z(view, 128)
    bc = np.clip(np.floor(pxy * (128.0 / np.asarray(image_size))).astype(np.int64), 0, 127)
    return front & (pz >= bz[bc[:, 1], bc[:, 0]] - BUST_SLACK)


def cut_strands(
    strands: Strands,
    stroke,
    view: View,
    image_size,
    *,
    front_only: bool = False,
    layer: float = FRONT_LAYER,
) -> CutResult:
    """Cut every strand the stroke crosses at its first crossing from the root.

    strands : the hair, world frame
    stroke : (K, 2) pixels in ``view``'s image of ``image_size = (W, H)``
    front_only : cut only strands in the front layer at the crossing (see the module doc)
    returns : :class:`CutResult`; :class:`ToolError` when the stroke crosses no strand
    """
    size = check_image_size(image_size, "cut")
    stroke = _distinct(check_polyline(stroke, "cut"))
    if len(stroke) < 2:
        raise ToolError("cut: the stroke has no length (its points coincide)")
    if len(strands) == 0:
        raise ToolError("cut: there is no hair to cut")
    xy, depth = project_points(strands.points, view, size, with_depth=front_only)
    seg, t, _, near = _crossings(xy, strands.segment_mask, stroke)
    if front_only and seg.size:
        keep = _front_layer(view, size, xy, depth, seg, t, layer, near)
        seg, t = seg[keep], t[keep]
    if seg.size == 0:
        hidden = " in the front layer" if front_only else ""
        raise ToolError(f"cut: the stroke crosses no strand{hidden}")
    # the first crossing from the root: the smallest (segment, t) per strand
    owner = strands.strand_index[seg]
    order = np.lexsort((t, seg))
    owner, seg, t = owner[order], seg[order], t[order]
    first = np.unique(owner, return_index=True)[1]
    owner, seg, t = owner[first], seg[first], t[first]
    local = seg - strands.offsets[owner]
    keep = strands.counts.copy()
    keep[owner] = local + 1
    ends = t * strands.segment_lengths[seg] > MIN_PIECE  # else the cut is at the segment's start
    cut_index, cut_t = owner[ends], t[ends]
    out = apply_cut(strands, keep, cut_index, cut_t)
    return CutResult(out, int(owner.size), len(strands) - len(out), keep, cut_index, cut_t.astype(np.float64))


def apply_cut(strands: Strands, keep, cut_index, cut_t) -> Strands:
    """The hair rebuilt from a recorded cut (see :class:`CutResult`); deterministic.

    Each strand keeps its first ``keep[i]`` vertices; the strands in ``cut_index``
    then end at ``lerp(v[keep - 1], v[keep], cut_t)``; strands with fewer than
    2 vertices are dropped. Per-vertex colours are cut the same way. An end point
    where the straight segment between two vertices outside the bust dips into it
    is pushed out to ``checks.BUST_OFFSET`` (no vertex inside the bust).
    """
    keep = np.asarray(keep, dtype=np.int64).reshape(-1)
    cut_index = np.asarray(cut_index, dtype=np.int64).reshape(-1)
    cut_t = np.asarray(cut_t, dtype=np.float64).reshape(-1)
    n = len(strands)
    if keep.shape != (n,) or cut_index.shape != cut_t.shape:
        raise ValueError(f"a cut needs one kept count per strand ({n}) and one t per cut strand")
    if keep.min(initial=1) < 0 or np.any(keep > strands.counts):
        raise ValueError("a cut keeps between 0 and all of a strand's vertices")
    if cut_index.size and (cut_index.min() < 0 or cut_index.max() >= n):
        raise ValueError("a cut names a strand that does not exist")
    if np.any(keep[cut_index] >= strands.counts[cut_index]) or np.any(keep[cut_index] < 1):
        raise ValueError("a cut strand must keep a segment's start and end")
    if np.any(~((cut_t > 0) & (cut_t <= 1))):
        raise ValueError("a cut's t must be in (0, 1]")
    total = keep.copy()
    total[cut_index] += 1  # the segment's end vertex, moved to the cut point below
    stays = total >= 2
    out = _truncated(strands, total, stays)
    if cut_index.size == 0:
        return out
    new_index = np.cumsum(stays) - 1
    live = stays[cut_index]
    ci, ct = cut_index[live], cut_t[live][:, None]
    a = strands.offsets[ci] + keep[ci] - 1  # the segment start, in the input
    dst = out.offsets[new_index[ci] + 1] - 1  # the last vertex, in the output
    p = np.array(out.points)
    p0 = strands.points[a].astype(np.float64)
    p1 = strands.points[a + 1].astype(np.float64)
    p[dst] = _outside_the_bust(p0 + ct * (p1 - p0), p0, p1)
    colors = out.colors
    if _per_vertex(strands):
        colors = np.array(colors)
        c0 = strands.colors[a].astype(np.float64)
        colors[dst] = c0 + ct * (strands.colors[a + 1].astype(np.float64) - c0)
    return _rebuild(out, p, colors)


def _outside_the_bust(ends: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Cut points (C, 3) on a chord that dips into the bust between two vertices outside it are
    pushed out to ``BUST_OFFSET`` (a fraction of a cell); the rest stay exactly on their segment."""
    from hairsketch.core.bust import Bust
    from hairsketch.tools.checks import push_out_of_bust

    bust = Bust.default()
    inside = bust.sdf(ends) < 0
    if inside.any():
        i = np.flatnonzero(inside)
        dips = (bust.sdf(p0[i]) >= 0) & (bust.sdf(p1[i]) >= 0)
        ends = ends.copy()
        ends[i[dips]] = push_out_of_bust(ends[i[dips]], bust)
    return ends


def _per_vertex(strands: Strands) -> bool:
    """Whether the strands carry one colour per vertex (T2's per-vertex colours)."""
    flag = getattr(strands, "per_vertex_colors", None)
    if flag is not None:
        return bool(flag)
    return strands.colors.shape[0] == strands.n_points and strands.n_points != len(strands)


def _truncated(strands: Strands, total: np.ndarray, stays: np.ndarray) -> Strands:
    """Each strand cut to its first ``total[i]`` vertices, the strands not in ``stays`` dropped."""
    counts = total[stays]
    offsets = np.concatenate([[0], np.cumsum(counts)])
    rows = np.repeat(strands.offsets[:-1][stays] - offsets[:-1], counts) + np.arange(offsets[-1])
    colors = strands.colors[rows] if _per_vertex(strands) else strands.colors[stays]
    return Strands(strands.points[rows], offsets, colors, strands.widths[stays])


def _rebuild(like: Strands, points: np.ndarray, colors: np.ndarray) -> Strands:
    return Strands(points, like.offsets, colors, like.widths)
