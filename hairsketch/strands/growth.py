"""Strand synthesis from a 3D orientation field, first pass (paper §4.3).

``grow_strands(field, bust, config)`` grows one strand from each scalp root
along the field, then runs the second pass (:mod:`hairsketch.strands.second_pass`).

The tracer advances **all strands together**, one loop iteration per step
(numpy, no per-strand loop). For a strand at ``p`` whose last segment has
direction ``prev``:

1. ``v`` = the field at ``p``, trilinear between cell centres (as
   :class:`~hairsketch.core.field.FieldSampler`), ``d = v / |v|``; a field
   that cancels there (``|v| ~ 0``) ends the strand.
2. Turn rule (:func:`turn_rule`): a turn from ``prev`` to ``d`` above
   ``stop_angle`` (150°) ends the strand; above ``mean_angle`` (60°) the step
   goes along ``(d + prev) / |d + prev|``.
3. Otherwise, where ``d`` and the previous step's ``d`` differ by less than
   ``AB2_ANGLE``, the step is second order (Adams-Bashforth,
   ``1.5 d - 0.5 d_last``, unit): the same field, followed with less drift on
   curls.
4. ``q = p + step * cell * direction``. A ``q`` closer than ``bust_offset`` to
   the bust is pushed out along the signed-distance gradient.
5. ``q`` outside the box, or whose nearest cell is invalid (``|v|^2 < 0.5``),
   ends the strand without ``q``, but with a shorter last step (beyond §4.3,
   ``end_level``): to where ``|v|``, linear between the trilinear field at
   ``p`` and at ``q``, falls to the strand's own level (0.5 +- 0.4, fixed by its
   index: :func:`end_levels`). Hems are then cut between the voxels, anywhere
   within 0.8 of a cell of the occupancy's boundary, not on the voxels' staircase.
6. Beyond §4.3: ``q`` in a cell the strand passed 12 or more cells of arc
   earlier ends it (:class:`_LoopGuard`). The field is stationary, so such a
   strand is on a closed streamline and would circle it up to ``max_length``
   (the coils of a bun).

After the second pass, beyond §4.3, the cells that fewer than 8 strands (but
at least 2) cross get clones of those strands beside them
(:mod:`~hairsketch.strands.thicken`, ``GrowthConfig.thicken``): a lock the
passes reached with a few strands reads as hair, not as strings.

**Roots** are ``bust.scalp_roots(n_roots, seed)``, pushed out to
``sdf >= ROOT_OFFSET`` (10 µm) so that no vertex is inside the bust. A root's
own cell is often invalid (hair starts at the surface; the cell is mostly
inside the head): while in invalid cells a strand steps along the root
normal, at most ``root_lift`` cells. Its first field step has no turn rule
(the normal is not a hair direction). A strand that never reaches a valid
cell, or that has fewer than ``min_length / step`` steps, is dropped, so
roots under no hair grow nothing. Beyond §4.3, roots *under* hair whose own
cells are empty (a network's field is often thin right on the scalp: the
nape, the temples) do grow: before tracing, the empty cells within
``root_lift`` of a root and ``scalp_reach`` cells of hair take that hair's
direction, along the scalp and up into the hair
(:func:`~hairsketch.strands.growth_volume.scalp_fill`).

The field and the bust's signed distance are sampled together, one gather
of 8 corners per point (4 floats: the field and the distance at the field's
cell centres), because per-step call overhead dominates the tail of the
loop. The field part equals ``FieldSampler`` inside the box (tested).

Lengths in :class:`GrowthConfig` are in cells of the field's box.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import NamedTuple

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.strands.growth_volume import ROOT_OFFSET, Collider, GrowthError, Volume, scalp_fill
from hairsketch.strands.thicken import ThickenConfig, thicken

__all__ = [
    "AB2_ANGLE",
    "ROOT_OFFSET",
    "Collider",
    "Traced",
    "GrowthConfig",
    "GrowthError",
    "SecondPassConfig",
    "Volume",
    "grow_from_points",
    "grow_strands",
    "scalp_start",
    "trace",
    "turn_rule",
]

#: Adams-Bashforth steps only where the field turns by less than this (degrees).
AB2_ANGLE = 30.0


@dataclass(frozen=True)
class SecondPassConfig:
    """The second pass (paper §4.3): strands for the valid cells no first-pass strand reached."""

    max_seeds: int = 1000
    """Most seed cells per round, drawn at random from the uncovered valid cells..."""
    seed_fraction: float = 0.25
    """...and at most this fraction of them."""
    max_length: float = 32.0
    """Each way from its seed a candidate grows at most this far (cells)."""
    rounds: int = 2
    """Seed, grow, connect; then again from the cells still uncovered."""
    min_length: float = 4.0
    """Candidates shorter than this (cells) are dropped."""
    match_radius: float = 2.5
    """A candidate vertex matches a guide vertex within this distance (cells)..."""
    match_angle: float = 30.0
    """...whose tangent differs by less than this (degrees)..."""
    match_curvature: float = 0.15
    """...and whose curvature differs by less than this (radians per cell)..."""
    match_curvature_rel: float = 0.5
    """...or by less than this fraction of the larger of the two curvatures."""
    match_fraction: float = 1.0 / 3.0
    """A guide is accepted when more than this fraction of consecutive vertices match."""
    window: int = 8
    """Guide vertices searched on each side of the predicted match."""
    connect_radius: float = 4.0
    """The new root is a scalp root within this distance (cells) of the guide's root."""
    connect_k: int = 6
    """How many of the guide's nearest roots the new strands are spread over."""
    direct: bool = False
    """A candidate whose root-side end reaches the scalp (within ``connect_radius`` of a root)
    is kept with that root, without a guide."""
    attach: float | None = 6.0
    """A candidate that neither matches a guide nor reaches the scalp joins the good strand with
    a vertex within this distance (cells) of its root-side end, as if that strand were its guide
    from there (None: dropped, as in the paper): the parts of a drawn outline that no root's
    streamline enters (a flaring side, the sheet over a shoulder) get hair..."""
    attach_angle: float = 45.0
    """...when their tangents there differ by less than this (degrees)..."""
    attach_from: float = 12.0
    """...and that vertex lies this far (cells) or farther from its strand's root (a join near the
    scalp sends a candidate of the hair's outer shell sticking out of the crown)."""


@dataclass(frozen=True)
class GrowthConfig:
    """Strand growth. Lengths are in cells of the field's box."""

    n_roots: int = 10000
    """Scalp roots (``Bust.scalp_roots``), one first-pass strand each at most."""
    seed: int = 0
    """Seed of the roots and of the second pass's seed cells."""
    step: float = 0.75
    """Step length, a fraction of a cell."""
    max_length: float = 320.0
    """Longest strand (cells)."""
    min_length: float = 2.0
    """First-pass strands with fewer than ``min_length / step`` steps are dropped."""
    stop_angle: float = 150.0
    """A turn above this (degrees) ends the strand."""
    mean_angle: float | None = 60.0
    """A turn above this (degrees) steps along the mean of ``d`` and the previous direction; None: never."""
    second_order: bool = True
    """Adams-Bashforth steps where the field turns gently (see the module doc)."""
    root_lift: float = 2.0
    """Largest distance (cells) grown along the root normal to reach a valid cell."""
    bust_offset: float = 0.2
    """Vertices keep at least this distance (cells) from the bust."""
    scalp_reach: float | None = 3.0
    """Roots under hair grow: empty cells on the scalp within this many cells of hair take its
    direction, along the scalp and up into the hair
    (:func:`~hairsketch.strands.growth_volume.scalp_fill`); None: roots in empty cells grow
    nothing."""
    end_level: float | None = 0.5
    """Sub-voxel ends: a strand that steps into an invalid cell ends with one more vertex where
    the trilinear ``|v|`` falls to this level on its last step (None: it ends at its last vertex
    in a valid cell, a voxel-stepped hem)."""
    end_spread: float = 0.8
    """Each strand's own end level lies in ``end_level +- end_spread / 2`` (:func:`end_levels`,
    fixed by the strand's index). Between a valid cell's centre and an empty one's the trilinear
    ``|v|`` falls linearly, so one level for all puts every tip on the cells' boundary (a hem on
    the voxel staircase, shifted half a cell); spread levels put the tips anywhere within
    ``end_spread`` of a cell of it. 0: one level."""
    second_pass: SecondPassConfig | None = dc_field(default_factory=SecondPassConfig)
    """The second pass; None to skip it."""
    thicken: ThickenConfig | None = dc_field(default_factory=ThickenConfig)
    """Beyond §4.3: clones of the strands that cross cells a few strands thin
    (:mod:`~hairsketch.strands.thicken`); None: none."""

    def __post_init__(self):
        for name in ("step", "max_length", "root_lift", "stop_angle"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise GrowthError(f"growth {name} must be a positive number, got {v!r}")
        if self.step >= 1.0:
            raise GrowthError(f"the growth step must be a fraction of a cell (< 1), got {self.step}")
        if (
            isinstance(self.n_roots, bool)
            or not isinstance(self.n_roots, (int, np.integer))
            or self.n_roots < 1
        ):
            raise GrowthError(f"n_roots must be a positive integer, got {self.n_roots!r}")
        if self.mean_angle is not None and not 0 < self.mean_angle <= 180:
            raise GrowthError(f"mean_angle must be in (0, 180] or None, got {self.mean_angle!r}")
        if self.scalp_reach is not None and not self.scalp_reach >= 0:
            raise GrowthError(f"scalp_reach must be >= 0 cells or None, got {self.scalp_reach!r}")
        if self.end_level is not None and not 0.0 < self.end_level < 1.0:
            raise GrowthError(f"end_level must be in (0, 1) or None, got {self.end_level!r}")
        if self.end_level is not None and not (
            0.0 <= self.end_spread
            and 0.0 < self.end_level - self.end_spread / 2
            and self.end_level + self.end_spread / 2 < 1.0
        ):
            raise GrowthError(
                f"end_level +- end_spread / 2 must lie in (0, 1), "
                f"got {self.end_level!r} +- {self.end_spread!r} / 2"
            )
        if not self.bust_offset >= 0 or not self.min_length >= 0:
            raise GrowthError("bust_offset and min_length must not be negative")


@functools.lru_cache(maxsize=8)
def _roots(bust, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    roots, normals = bust.scalp_roots(n, seed)
    roots = bust.project_out(roots.astype(np.float64), ROOT_OFFSET)
    normals = normals.astype(np.float64)
    for a in (roots, normals):
        a.flags.writeable = False
    return roots, normals


def scalp_start(bust, config: GrowthConfig) -> tuple[np.ndarray, np.ndarray]:
    """The roots (S, 3) float64 pushed out to ``ROOT_OFFSET`` and their unit normals (S, 3).

    Cached per bust, count and seed (read-only arrays).
    """
    return _roots(bust, int(config.n_roots), int(config.seed))


# -- the tracer --------------------------------------------------------------------
def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt(np.maximum(np.einsum("ij,ij->j", v, v), 1e-30))


def turn_rule(d: np.ndarray, prev: np.ndarray, stop_angle: float, mean_angle: float | None):
    """The §4.3 turn rule for unit directions ``d`` and ``prev`` (3, N).

    returns : step directions (3, N) float64 (``d``, or the unit mean of ``d``
      and ``prev`` where the turn exceeds ``mean_angle``), stop (N,) bool (the
      turn exceeds ``stop_angle``), mean (N,) bool (the mean was taken)
    """
    d = np.array(d, dtype=np.float64)
    cos = np.einsum("ij,ij->j", d, prev)
    stop = cos < np.cos(np.radians(stop_angle))
    mean = ~stop & (cos < (-2.0 if mean_angle is None else np.cos(np.radians(mean_angle))))
    if mean.any():
        cols = np.flatnonzero(mean)
        m = d[:, cols] + prev[:, cols]
        m2 = np.einsum("ij,ij->j", m, m)
        d[:, cols] = m / np.sqrt(np.maximum(m2, 1e-30))
        stop[cols[m2 < 1e-12]] = True  # an exact reversal has no mean
        mean[cols[m2 < 1e-12]] = False
    return d, stop, mean


#: Every this many steps a strand records its cell as an anchor.
_LOOP_EVERY = 16
#: Anchors kept per strand.
_LOOP_SLOTS = 8


class _LoopGuard:
    """Ends strands that come back to a cell they passed one anchor or more ago.

    The field does not change, so such a strand would go round the same closed
    loop until ``max_length`` (the coils of a bun do this). Each strand records
    its cell every ``_LOOP_EVERY`` steps (12 cells of arc at the default step)
    and keeps the last ``_LOOP_SLOTS`` of them; at every step its cell is
    compared with all of them but the newest.
    """

    def __init__(self, n: int):
        self.cells = np.full((_LOOP_SLOTS, n), -1, dtype=np.int64)
        self.newest = 0

    def keep(self, rows: np.ndarray) -> None:
        self.cells = np.take(self.cells, rows, axis=1)

    def revisits(self, cells: np.ndarray, k: int) -> np.ndarray | None:
        """(A,) bool: ``cells`` (A,) at step ``k`` is one of the older anchors (None: not
        checked at this step); records the anchors."""
        hit = None
        for j in range(_LOOP_SLOTS):
            if j != self.newest:
                hit = (self.cells[j] == cells) if hit is None else hit | (self.cells[j] == cells)
        if k % _LOOP_EVERY == 0:
            self.newest = (k // _LOOP_EVERY) % _LOOP_SLOTS
            self.cells[self.newest] = cells
        return hit


def trace(
    vol: Volume,
    starts,
    directions,
    config: GrowthConfig,
    *,
    sign=1.0,
    lift=False,
    collider=None,
    min_vertices=1,
    max_length=None,
    bust_stops=False,
):
    """Grow polylines from ``starts`` along ``sign`` times the field, all together.

    starts : (S, 3) world; directions : (S, 3) unit root normals, grown along
      while in invalid cells when ``lift`` (else a start in an invalid cell stays alone)
    sign : 1, -1 (against the field) or an (S,) array of those
    collider : a :class:`Collider` to keep the strands out of the bust (the volume's bust)
    min_vertices : above 1, keep only strands that reached a valid cell with this many vertices
    max_length : cells, instead of ``config.max_length``
    bust_stops : a step that would need a push out of the bust ends the strand instead
    returns : :class:`Traced` (points, offsets, index, cells)
    """
    starts = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    n = len(starts)
    h = config.step * vol.box.cell
    max_lift = config.root_lift * vol.box.cell + 1e-9
    cos_stop = np.cos(np.radians(config.stop_angle))
    cos_mean = -2.0 if config.mean_angle is None else np.cos(np.radians(config.mean_angle))
    cos_ab2 = np.cos(np.radians(AB2_ANGLE)) if config.second_order else 2.0
    offset = -np.inf if collider is None else collider.offset + vol.sdf_slack  # tested, then exact
    start32 = np.ascontiguousarray(starts.T, dtype=np.float32)  # (3, S): state is column-wise, float32
    vals, cells = vol.sample(start32)
    valid0 = vol.valid_padded[cells]
    reached = valid0.copy()
    rec_ids, rec_pts, rec_alive = [np.arange(n)], [_packed(start32, cells)], [np.ones(n, dtype=bool)]

    ids = np.flatnonzero(valid0 | lift)
    p, vals = start32[:, ids], vals[:, ids]
    signs = np.broadcast_to(np.asarray(sign, dtype=np.float32), (n,))[ids]
    normal = np.ascontiguousarray(np.asarray(directions, dtype=np.float32).reshape(-1, 3)[ids].T)
    prev, d_last = normal.copy(), np.zeros_like(p)
    lifting = ~valid0[ids]
    fresh = np.ones(len(ids), dtype=bool)  # no field step taken yet: no turn rule
    lifted = np.zeros(len(ids))
    act = np.ones(len(ids), dtype=bool)
    loops = _LoopGuard(len(ids))
    for k in range(1, int(np.ceil((max_length or config.max_length) / config.step)) + 1):
        alive = np.count_nonzero(act)
        if alive == 0:
            break
        if alive < 0.9 * len(act):  # drop the finished strands now and then
            sel = np.flatnonzero(act)
            ids, lifting, fresh, lifted, act = ids[sel], lifting[sel], fresh[sel], lifted[sel], act[sel]
            signs = signs[sel]
            loops.keep(sel)
            p, vals, prev, d_last, normal = (np.take(a, sel, axis=1) for a in (p, vals, prev, d_last, normal))
        v = vals[:3] * signs
        n2 = np.einsum("ij,ij->j", v, v)
        d = v / np.sqrt(np.maximum(n2, 1e-30))
        cos = np.einsum("ij,ij->j", d, prev)
        special = fresh | lifting
        stop = ((cos < cos_stop) & ~special) | ((n2 < 1e-12) & ~lifting)
        mean = (cos < cos_mean) & ~special & ~stop
        if mean.any():
            cols = np.flatnonzero(mean)
            m = d[:, cols] + prev[:, cols]
            m2 = np.einsum("ij,ij->j", m, m)
            d[:, cols] = m / np.sqrt(np.maximum(m2, 1e-30))
            stop[cols[m2 < 1e-12]] = True  # an exact reversal has no mean
        c2 = np.einsum("ij,ij->j", d, d_last)
        step = (1.5 * d - 0.5 * d_last) / np.sqrt(np.maximum(2.5 - 1.5 * c2, 1e-6))
        plain = np.flatnonzero(special | mean | (c2 <= cos_ab2))
        step[:, plain] = d[:, plain]
        if lifting.any():
            cols = np.flatnonzero(lifting)
            step[:, cols], d[:, cols] = normal[:, cols], 0.0
        q = p + np.float32(h) * step
        v_p = vals[:3]
        vals, cells = vol.sample(q, clip=False)
        moved = np.flatnonzero((vals[3] < offset) & act)
        if moved.size and not bust_stops:
            q[:, moved] = collider.push(q[:, moved])
            vals[:, moved], cells[moved] = vol.sample(q[:, moved], clip=False)
            step[:, moved] = _unit(q[:, moved] - p[:, moved])
        valid = vol.valid_padded[cells]
        lifted[lifting] += h
        ending = act & ~stop & ~valid & ~lifting  # left the hair: a sub-voxel last vertex
        if moved.size and bust_stops:
            valid[moved] = False
        act = act & ~stop & (valid | (lifting & (lifted + h <= max_lift)))
        looped = loops.revisits(cells, k)
        if looped is not None:
            act &= ~looped
        reached[ids[act & valid]] = True
        rec_ids.append(ids)
        shown = act
        if config.end_level is not None and ending.any():
            q_end, ok = _end_vertex(vol, p, q, v_p, vals, ending, ids, config)
            if ok.size:
                shown = act.copy()
                shown[ok] = True
                q[:, ok] = q_end  # in place: these strands take no further step
                cells[ok] = vol.padded_cells(q_end)
        rec_pts.append(_packed(q, cells))
        rec_alive.append(shown)
        fresh &= lifting
        lifting &= ~valid
        p, prev, d_last = q, step, d
    return _assemble(n, (rec_ids, rec_pts, rec_alive), reached if min_vertices > 1 else None, min_vertices)


def end_levels(ids: np.ndarray, config: GrowthConfig) -> np.ndarray:
    """ids (A,) strand indices -> (A,) float64, each strand's end level (``config.end_spread``):
    ``end_level + end_spread * (u - 0.5)`` with ``u`` the fractional part of ``id`` times the
    golden ratio (fixed per strand, evenly spread over any run of indices)."""
    u = np.modf(np.asarray(ids, np.float64) * 0.6180339887498949)[0]
    return config.end_level + config.end_spread * (u - 0.5)


def _end_vertex(vol, p, q, v_p, v_q, ending, ids, config):
    """The sub-voxel last vertices of strands that step from ``p`` to ``q`` (3, A) into an invalid
    cell (``ending`` (A,) bool): where ``|v|``, linear between the trilinear field at p and q
    (``v_p`` (3, A), ``v_q`` (4, A)), falls to each strand's :func:`end_levels` (``ids`` (A,)
    its strand indices).

    returns : the vertices (3, E) float32 and their columns (E,) among A; strands whose crossing
      lies within 0.05 of a step of ``p`` get none
    """
    cols = np.flatnonzero(ending)
    a = np.sqrt(np.einsum("ij,ij->j", v_p[:, cols], v_p[:, cols]))
    b = np.sqrt(np.einsum("ij,ij->j", v_q[:3, cols], v_q[:3, cols]))
    t = np.clip((a - end_levels(ids[cols], config)) / np.maximum(a - b, 1e-6), 0.0, 1.0)
    t = np.where(a > b, t, 0.0)
    keep = t > 0.05
    cols, t = cols[keep], t[keep].astype(np.float32)
    return p[:, cols] + t * (q[:, cols] - p[:, cols]), cols


def _packed(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(N,) complex128 records: a vertex (3, N) float32 and its cell as int32, 16 bytes each."""
    rec = np.empty((points.shape[1], 4), dtype=np.float32)
    rec[:, :3] = points.T
    rec.view(np.int32)[:, 3] = cells
    return rec.view(np.complex128).ravel()


class Traced(NamedTuple):
    """What :func:`trace` grew."""

    points: np.ndarray
    """(N, 3) float32 vertices, strand after strand."""
    offsets: np.ndarray
    """(K + 1,) int64."""
    index: np.ndarray
    """(K,) int64: strand ``j`` grew from ``starts[index[j]]``."""
    cells: np.ndarray
    """(N,) int64 nearest cell of each vertex, flat in the padded grid (``Volume.padded_cells``)."""


def _assemble(n, recs, reached, min_vertices) -> Traced:
    """Pack per-step records into strands: vertex ``k`` of a strand is its step ``k``.

    recs : per step lists of (A,) strand ids, (A,) packed vertices (:func:`_packed`), (A,) recorded;
    reached : (n,) bool, or None to keep every strand
    """
    rec_ids, rec_pts, rec_alive = recs
    alive = np.concatenate(rec_alive)
    all_ids = np.concatenate(rec_ids)
    counts = np.bincount(all_ids[alive], minlength=n)
    if reached is None:
        index = np.arange(n)
    else:
        index = np.flatnonzero(reached & (counts >= min_vertices))
        keep = np.zeros(n, dtype=bool)
        keep[index] = True
        alive &= keep[all_ids]
    alive = np.flatnonzero(alive)
    steps = np.repeat(np.arange(len(rec_ids)), [len(i) for i in rec_ids])[alive]
    all_ids = all_ids[alive]
    offsets = np.concatenate([[0], np.cumsum(counts[index])]).astype(np.int64)
    start = np.zeros(n, dtype=np.int64)
    start[index] = offsets[:-1]
    dest = start[all_ids] + steps
    out = np.empty(len(dest), dtype=np.complex128)
    out[dest] = np.concatenate(rec_pts)[alive]  # one 16-byte scatter: the vertices are in step order
    out = out.view(np.float32).reshape(-1, 4)
    return Traced(out[:, :3].copy(), offsets, index, out.view(np.int32)[:, 3].astype(np.int64))


# -- public entry points ---------------------------------------------------------
def grow_from_points(
    field, starts, directions=None, bust=None, config: GrowthConfig | None = None, guide=None
) -> Strands:
    """One polyline per start point along the field: no second pass, nothing dropped.

    starts : (S, 3) world; directions : (S, 3) unit lift directions, followed while a
      start is in an invalid cell (None: such a start gives a 1-vertex strand)
    bust : vertices keep ``config.bust_offset`` cells from it when given
    guide : an :class:`~hairsketch.strands.growth_volume.ImageGuide`, as :func:`grow_strands`'s
    returns : Strands, S strands, the i-th starting at ``starts[i]``
    """
    config = config or GrowthConfig(second_pass=None)
    vol = Volume(field, bust, guide)
    starts = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    dirs = np.zeros_like(starts) if directions is None else np.asarray(directions, dtype=np.float64)
    collider = None if bust is None else Collider(bust, config.bust_offset * vol.box.cell)
    grown = trace(vol, starts, dirs, config, lift=directions is not None, collider=collider)
    return Strands(grown.points, grown.offsets)


def grow_strands(field, bust=None, config: GrowthConfig | None = None, first=None, guide=None) -> Strands:
    """Strands grown from the scalp along an orientation field (paper §4.3), both passes.

    field : OrientationField or (3, D, H, W) float array over FULL or HALF
      (root-to-tip directions; NaN raises :class:`GrowthError`)
    bust : the bust whose scalp holds the roots (``Bust.default()`` when None)
    config : :class:`GrowthConfig` (defaults when None)
    first : (K, 3) world points whose cells the second pass seeds first, each that no strand
      reached yet, keeping those that trace back to the scalp without a guide too (the input
      view's strokes: :func:`~hairsketch.pipeline.build_from_orientation`); None: none
    guide : an :class:`~hairsketch.strands.growth_volume.ImageGuide`: in its cells every pass
      follows its map's (x, y) at the map's own resolution (the input view's; None: the field only)
    returns : Strands, each starting at a scalp root; empty when the field has no valid cell
    """
    config = config or GrowthConfig()
    if bust is None:
        from hairsketch.core.bust import Bust

        bust = Bust.default()
    roots, normals = scalp_start(bust, config)
    if config.scalp_reach is not None:
        field = scalp_fill(field, bust, roots, config.scalp_reach, config.root_lift)
    vol = Volume(field, bust, guide)
    if not vol.valid.any():
        return Strands.empty()
    collider = Collider(bust, config.bust_offset * vol.box.cell)
    min_vertices = max(int(np.ceil(config.min_length / config.step)) + 1, 2)
    grown = trace(vol, roots, normals, config, lift=True, collider=collider, min_vertices=min_vertices)
    good = Strands(grown.points, grown.offsets)
    if config.second_pass is None or len(good) == 0:
        return good
    from hairsketch.strands.second_pass import second_pass

    cells = None
    if first is not None and len(first):
        cells = vol.padded_cells(np.ascontiguousarray(np.asarray(first, np.float32).reshape(-1, 3).T))
    extra = second_pass(vol, good, grown.cells, grown.index, roots, config, collider, cells)
    out = Strands.concatenate([good, extra])
    if config.thicken is not None:
        more = thicken(vol, out, roots, collider, config.thicken, config.step, config.min_length, config.seed)
        out = Strands.concatenate([out, more])
    return out
