"""The second pass of strand synthesis (paper §4.3): hair for the cells the first pass missed.

Seeds are valid cells that no first-pass ("good") strand passed through,
drawn at random (at most ``max_seeds``, and ``seed_fraction`` of them, per
round). From each seed's cell centre a candidate grows along the field in
both directions (as Hair-GAN does: backward along ``-v``, forward along
``v``, the same tracer and rules, at most ``max_length`` cells each way,
ending where it would enter the bust), joined root side first.

A candidate is connected to the scalp through a **guide**, the most similar
good strand, all candidates at once:

1. *Votes.* Every fourth candidate vertex looks at the good vertex kept for
   its cell and its 6 face neighbours (one per cell, the last written),
   takes the nearest, and votes for its strand if they match: within
   ``match_radius`` cells, tangents within ``match_angle``, curvatures
   (turning angle over two steps each side, radians per cell) within
   ``match_curvature`` or ``match_curvature_rel`` of the larger one. The
   guide is the strand with the most votes; its closest vote is the anchor
   ``(i_a, j_a)`` (candidate vertex, guide vertex).
2. *Run.* Both were grown with the same step, so candidate vertex ``i``
   corresponds to guide vertex ``j_a + i - i_a``; the nearest guide vertex
   within ``window`` of that is its match, tested as above, for every other
   candidate vertex. The guide is accepted when the longest run of
   consecutive matching vertices holds more than ``match_fraction`` (1/3) of
   them.
3. *Connection.* At the run's first vertex ``I`` (matched to guide vertex
   ``J``), the candidate continues toward the root along the guide: the
   guide's vertices ``0..J - 1``, displaced by an offset that blends
   linearly in arc length from ``r - g_0`` at the guide's root to
   ``c_I - g_J`` at the join, where ``r`` is one of the ``connect_k`` scalp
   roots nearest the guide's root (spread over the candidates), within
   ``connect_radius``. The strand is then ``r``, the displaced guide (pushed
   out of the bust), and the candidate from ``I`` on; vertices before ``I``
   are dropped. Candidates with no guide, a run too short, ``J = 0`` or no
   root near are dropped.

Beyond §4.3 (``direct``): a candidate with no guide whose root-side end,
grown against the field until it would enter the bust, lies within
``connect_radius`` of a scalp root is kept as it is, joined to that root by
a straight run pushed out of the bust. Hair that the first pass's strands
miss because their streamlines part from it (the front sheet of hair that
falls over the shoulders while the strands above it go down the back) is
often reached by tracing back from it to the scalp, and matches no guide
over a third of its length.

Beyond §4.3 too (``attach``, on by default): a candidate still unconnected whose root-side
end lies within ``attach`` cells of a good strand's vertex (at least ``attach_from`` cells from
that strand's root, tangents within ``attach_angle``) is connected as above with that strand
as its guide, joined at that vertex (``I = 0``). Where a drawn outline flares out or a sheet of
hair hangs apart from the rest (its cells valid, but no root's streamline enters them and their
own streamlines end before the scalp), the strand next to it carries them to a root.

After each round the new strands' cells count as covered, and the next
round seeds from the cells still uncovered.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.strands import Strands

__all__ = ["second_pass", "grow_candidates", "nth_true", "settle", "vertex_curvature", "vertex_tangents"]

_NEIGHBOURS = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


# -- per-vertex geometry at gathered vertices ------------------------------------
def vertex_tangents(points: np.ndarray, idx: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Unit central-difference tangents (..., 3) at vertices ``idx`` (...) of packed strands.

    first, last : (...) the first and last vertex of each one's strand
    """
    t = points[np.minimum(idx + 1, last)] - points[np.maximum(idx - 1, first)]
    n = np.linalg.norm(t, axis=-1, keepdims=True)
    return t / np.maximum(n, 1e-12)


def vertex_curvature(points, idx, first, last, cell: float, span: int = 2) -> np.ndarray:
    """Turning angle over ``span`` vertices each side per unit length, in radians per cell (...)."""
    a = points[idx] - points[np.maximum(idx - span, first)]
    b = points[np.minimum(idx + span, last)] - points[idx]
    la, lb = np.linalg.norm(a, axis=-1), np.linalg.norm(b, axis=-1)
    ok = (la > 0) & (lb > 0)
    cos = np.einsum("...i,...i->...", a, b) / np.where(ok, la * lb, 1.0)
    ang = np.arccos(np.clip(cos, -1.0, 1.0))
    return np.where(ok, ang / np.where(ok, 0.5 * (la + lb), 1.0), 0.0) * cell


# -- candidates ---------------------------------------------------------------------
def grow_candidates(vol, seeds: np.ndarray, config, collider) -> Strands:
    """Candidates grown both ways from seed points (S, 3): backward part reversed, then forward.

    Each way grows at most ``second_pass.max_length`` cells and ends where it would enter the bust.

    returns : Strands, one per seed (the seed is a vertex of its candidate)
    """
    from hairsketch.strands.growth import trace

    s = len(seeds)
    both = np.concatenate([seeds, seeds])
    sign = np.repeat([1.0, -1.0], s)
    sp = config.second_pass
    pts, off, _, _ = trace(
        vol,
        both,
        np.zeros_like(both),
        config,
        sign=sign,
        collider=collider,
        max_length=sp.max_length,
        bust_stops=True,
    )
    pf, pb, of, ob = pts, pts, off[: s + 1], off[s:]
    cf, cb = np.diff(of), np.diff(ob)
    counts = cb + cf - 1
    offsets = np.concatenate([[0], np.cumsum(counts)])
    owner = np.repeat(np.arange(len(seeds)), counts)
    k = np.arange(offsets[-1]) - offsets[owner]  # vertex number within its candidate
    back = k < cb[owner]
    src_b = ob[owner] + cb[owner] - 1 - k  # reversed backward part, ending at the seed
    src_f = of[owner] + k - cb[owner] + 1  # forward part after the seed
    pts = np.where(back[:, None], pb[np.where(back, src_b, 0)], pf[np.where(back, 0, src_f)])
    return Strands(pts, offsets)


# -- matching ----------------------------------------------------------------------
class _Guides:
    """The good strands, indexed for matching: one vertex per cell, and per-vertex strand ranges."""

    def __init__(self, vol, good: Strands, cells: np.ndarray):
        self.p = good.points
        self.sid = good.strand_index
        self.offsets = good.offsets
        self.rep = np.full(vol.valid_padded.size, -1, dtype=np.int64)  # over the padded grid
        self.rep[cells] = np.arange(good.n_points)
        self.covered = self.rep >= 0

    def ends(self, gi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The first and last vertex of the strands of good vertices ``gi``."""
        s = self.sid[gi]
        return self.offsets[s], self.offsets[s + 1] - 1


def _match(vol, guides: _Guides, cand: Strands, sp, cell: float):
    """Guide, anchor and longest matching run per candidate (see the module doc).

    returns : ok (C,) bool, guide strand (C,), join candidate vertex I (C,) and guide vertex J (C,),
      both local indices
    """
    C = len(cand)
    cp = cand.points.astype(np.float64)
    cfirst, clast = cand.offsets[:-1], cand.offsets[1:] - 1
    cos_a = np.cos(np.radians(sp.match_angle))
    radius = sp.match_radius * cell
    none = (np.zeros(C, bool), np.zeros(C, np.int64), np.zeros(C, np.int64), np.zeros(C, np.int64))

    def features(points, idx, first, last):
        return vertex_tangents(points, idx, first, last), vertex_curvature(points, idx, first, last, cell)

    c_sid = cand.strand_index

    def test(ci, gi, dist):
        """The match flags (K,) of candidate vertices ci (K,) against guide vertices gi (K,)."""
        tc, kc = features(cp, ci, cfirst[c_sid[ci]], clast[c_sid[ci]])
        tg, kg = features(guides.p, gi, *guides.ends(gi))
        ok = (dist <= radius) & (np.einsum("ij,ij->i", tc, tg) >= cos_a)
        tol = np.maximum(sp.match_curvature, sp.match_curvature_rel * np.maximum(kc, kg))
        return ok & (np.abs(kc - kg) <= tol)

    # 1. votes from every fourth vertex: the nearest good vertex kept in its cell or a face neighbour
    local = np.arange(cand.n_points) - cand.offsets[:-1][c_sid]
    sub = np.flatnonzero(local % 4 == 0)
    cells = vol.padded_cells(np.ascontiguousarray(cand.points[sub].T))
    D, H, W = vol.dims
    steps = _NEIGHBOURS @ np.array([(H + 4) * (W + 4), W + 4, 1])
    gi = guides.rep[np.clip(cells[:, None] + steps[None], 0, guides.rep.size - 1)]  # (K, 7)
    dist = np.linalg.norm(cp[sub][:, None] - guides.p[np.maximum(gi, 0)], axis=-1)
    dist[gi < 0] = np.inf
    best = np.argmin(dist, axis=1)
    k_all = np.arange(len(sub))
    row = np.flatnonzero(dist[k_all, best] <= radius)
    row = row[test(sub[row], gi[row, best[row]], dist[row, best[row]])]
    if row.size == 0:
        return none
    vote_c = c_sid[sub[row]]
    vote_g = gi[row, best[row]]
    vote_s = guides.sid[vote_g]
    vote_d = dist[row, best[row]]
    # the guide: the most voted strand per candidate; its anchor: the closest such vote
    n_guides = int(guides.sid.max()) + 1
    key = vote_c * n_guides + vote_s
    uniq, count = np.unique(key, return_counts=True)
    u_c = uniq // n_guides
    order = np.lexsort((-count, u_c))
    first_of = order[np.r_[True, u_c[order][1:] != u_c[order][:-1]]]
    guide = np.full(C, -1, dtype=np.int64)
    guide[u_c[first_of]] = uniq[first_of] % n_guides
    mine = vote_s == guide[vote_c]
    o = np.lexsort((vote_d, ~mine, vote_c))
    head = o[np.r_[True, vote_c[o][1:] != vote_c[o][:-1]]]
    head = head[mine[head]]
    has_guide = np.zeros(C, bool)
    has_guide[vote_c[head]] = True
    anchor_i = np.zeros(C, np.int64)
    anchor_j = np.zeros(C, np.int64)
    anchor_i[vote_c[head]] = sub[row[head]] - cand.offsets[vote_c[head]]
    anchor_j[vote_c[head]] = vote_g[head] - guides.offsets[guide[vote_c[head]]]

    # 2. runs along the guide, every other vertex, within a window around the predicted vertex
    sub = np.flatnonzero(local % 2 == 0)
    sub_c = c_sid[sub]
    keep = has_guide[sub_c]
    sub, sub_c = sub[keep], sub_c[keep]
    g = guide[sub_c]
    g0, gn = guides.offsets[g], guides.offsets[g + 1] - 1
    pred = g0 + anchor_j[sub_c] + (sub - cand.offsets[sub_c]) - anchor_i[sub_c]
    w = np.arange(-sp.window, sp.window + 1)
    cand_j = pred[:, None] + w[None]
    inside = (cand_j >= g0[:, None]) & (cand_j <= gn[:, None])
    cand_j = np.clip(cand_j, g0[:, None], gn[:, None])
    dist = np.linalg.norm(cp[sub][:, None] - guides.p[cand_j], axis=-1)
    dist[~inside] = np.inf
    jcol = np.argmin(dist, axis=1)
    jbest = cand_j[np.arange(len(sub)), jcol]
    match = test(sub, jbest, dist[np.arange(len(sub)), jcol])

    # 3. the longest run of consecutive matches per candidate, and where it starts
    new_c = np.r_[True, sub_c[1:] != sub_c[:-1]]
    start = match & (new_c | ~np.r_[False, match[:-1]])
    run = np.cumsum(start) - 1
    runs = np.flatnonzero(start)
    if runs.size == 0:
        return none
    length = np.bincount(run[match], minlength=runs.size)
    run_c = sub_c[runs]
    o = np.lexsort((-length, run_c))
    top = o[np.r_[True, run_c[o][1:] != run_c[o][:-1]]]
    n_sub = np.bincount(sub_c, minlength=C)
    ok = np.zeros(C, bool)
    c_top = run_c[top]
    ok[c_top] = length[top] > sp.match_fraction * n_sub[c_top]
    join_i = np.zeros(C, np.int64)
    join_j = np.zeros(C, np.int64)
    join_i[c_top] = sub[runs[top]] - cand.offsets[c_top]
    join_j[c_top] = jbest[runs[top]] - guides.offsets[guide[c_top]]
    ok &= join_j >= 1
    return ok, np.maximum(guide, 0), join_i, join_j


# -- connection --------------------------------------------------------------------
def nth_true(ok: np.ndarray, n: np.ndarray) -> np.ndarray:
    """ok (C, K) bool, n (C,) int -> (C,) the column of each row's ``n``-th True (from 0; 0 for a
    row with fewer)."""
    rank = np.cumsum(ok, axis=1) - 1
    return np.argmax(ok & (rank == np.asarray(n)[:, None]), axis=1)


def _connect(guides: _Guides, cand: Strands, guide, join_i, join_j, roots, sp, cell, counter):
    """The connected strands (see the module doc) and which candidates made it (C,) bool.

    roots : (positions (R, 3), their cKDTree, root index (S,) of each good strand)
    """
    root_pos, tree, root_id = roots
    C = len(guide)
    k = min(sp.connect_k + 1, len(root_pos))
    dist, nbr = tree.query(root_pos[root_id[guide]], k=k)
    dist, nbr = dist.reshape(C, k), nbr.reshape(C, k)
    near = (nbr != root_id[guide][:, None]) & (dist <= sp.connect_radius * cell)
    n_ok = near.sum(axis=1)
    made = n_ok > 0
    if not made.any():
        return Strands.empty(), made, np.zeros(0, bool)
    pick = (np.arange(C) + counter) % np.maximum(n_ok, 1)  # spread candidates over the roots
    root = root_pos[nbr[np.arange(C), nth_true(near, pick)]]
    idx = np.flatnonzero(made)
    guide, join_i, join_j, root = guide[idx], join_i[idx], join_j[idx], root[idx]
    # the displaced guide part: guide vertices 0..J, offset blended by arc length
    n_ext = join_j  # vertices 0..J-1 are kept (J is replaced by the candidate's vertex I)
    owner = np.repeat(np.arange(len(idx)), join_j + 1)
    local = np.arange(owner.size) - np.repeat(np.cumsum(join_j + 1) - (join_j + 1), join_j + 1)
    gp = guides.p[guides.offsets[guide][owner] + local]
    seg = np.r_[0.0, np.linalg.norm(np.diff(gp, axis=0), axis=1)]
    seg[local == 0] = 0.0
    arc = np.cumsum(seg)
    arc -= np.repeat(arc[np.cumsum(join_j + 1) - (join_j + 1)], join_j + 1)
    total = np.repeat(arc[np.cumsum(join_j + 1) - 1], join_j + 1)
    t = np.where(total > 0, arc / np.maximum(total, 1e-12), 0.0)[:, None]
    c_join = cand.points[cand.offsets[idx] + join_i].astype(np.float64)
    g_root, g_join = guides.p[guides.offsets[guide]], guides.p[guides.offsets[guide] + join_j]
    ext = gp + (1.0 - t) * (root - g_root)[owner] + t * (c_join - g_join)[owner]
    ext_keep = local < n_ext[owner]
    # the candidate from I on
    tail_n = cand.counts[idx] - join_i
    t_owner = np.repeat(np.arange(len(idx)), tail_n)
    t_local = np.arange(t_owner.size) - np.repeat(np.cumsum(tail_n) - tail_n, tail_n)
    tail = cand.points[cand.offsets[idx][t_owner] + join_i[t_owner] + t_local].astype(np.float64)
    pts = np.concatenate([ext[ext_keep], tail])
    own = np.concatenate([owner[ext_keep], t_owner])
    order = np.argsort(own, kind="stable")
    counts = n_ext + tail_n
    guided = np.concatenate([local[ext_keep] > 0, np.zeros(len(tail), bool)])[order]  # displaced, not roots
    return Strands(pts[order], np.concatenate([[0], np.cumsum(counts)])), made, guided


def second_pass(vol, good: Strands, cells, root_id, roots, config, collider, first=None) -> Strands:
    """Strands for the valid cells that the good strands missed (see the module doc).

    vol : the growth :class:`~hairsketch.strands.growth.Volume`; good : first-pass strands,
    cells (N,) the padded cell of each of their vertices, root_id (S,) their index into
    ``roots`` (R, 3), the scalp roots
    returns : the new strands only, each starting at a scalp root
    """
    sp = config.second_pass
    box, cell = vol.box, vol.box.cell
    rng = np.random.default_rng([int(config.seed), 4303])
    guides = _Guides(vol, good, cells)
    covered = guides.covered.copy()  # over the padded grid
    tree = (roots, cKDTree(roots), np.asarray(root_id))
    min_vertices = int(np.ceil(sp.min_length / config.step)) + 1
    out = []
    rounds: list = []
    if first is not None:  # the cells asked for first (the strokes' cells), every one, guideless too
        first = np.unique(np.asarray(first, np.int64))
        rounds.append(("first", first))
    rounds += [("random", None)] * int(sp.rounds)
    near = None  # the good vertices' tree, made when a round first attaches
    for r, (kind, chosen) in enumerate(rounds):
        if kind == "first":
            seeds = chosen[vol.valid_padded[chosen] & ~covered[chosen]]
        else:
            seeds = np.flatnonzero(vol.valid_padded & ~covered)
            if seeds.size:
                n_seeds = max(1, min(int(sp.max_seeds), int(np.ceil(sp.seed_fraction * seeds.size))))
                seeds = np.sort(rng.choice(seeds, size=n_seeds, replace=False))
        if seeds.size == 0:
            continue
        start = box.grid_to_world(vol.unpad(seeds))
        cand = grow_candidates(vol, start, config, collider)
        cand = cand.subset(np.flatnonzero(cand.counts >= min_vertices))
        if len(cand) == 0:
            continue
        ok, guide, join_i, join_j = _match(vol, guides, cand, sp, cell)
        got = []
        taken = ok.copy()
        if sp.direct or kind == "first":
            rest = np.flatnonzero(~ok)
            reach, step = sp.connect_radius * cell, config.step * cell
            direct, kept = _direct(vol, collider, cand.subset(rest), roots, tree[1], reach, step)
            got.append(direct)
            taken[rest[kept]] = True
        if sp.attach is not None:  # what is still unconnected joins the nearest good strand
            rest = np.flatnonzero(~taken)
            near = near or _Nearest(good)
            low = max(1, int(np.ceil(sp.attach_from / config.step)))
            hit, g, j = near.attach(cand.subset(rest), sp.attach * cell, sp.attach_angle, low)
            at = rest[hit]
            ok[at], guide[at], join_i[at], join_j[at] = True, g[hit], 0, j[hit]
        idx = np.flatnonzero(ok)
        if idx.size:
            new, made, guided = _connect(
                guides, cand.subset(idx), guide[idx], join_i[idx], join_j[idx], tree, sp, cell, r
            )
            if len(new):
                got.append(settle(vol, collider, new, guided, 1.5 * config.step * cell))
        new = Strands.concatenate(got) if got else Strands.empty()
        if len(new) == 0:
            continue
        covered[vol.padded_cells(np.ascontiguousarray(new.points.T))] = True
        out.append(new)
    return Strands.concatenate(out)


def _direct(vol, collider, cand: Strands, roots: np.ndarray, tree, radius: float, step: float):
    """The candidates whose root-side end (their first vertex, grown against the field until
    the bust or the hair's end) lies within ``radius`` of a scalp root, joined to that root by
    a straight run of vertices ``step`` apart, all but the root pushed out of the bust (the
    seed, a valid cell's centre, may lie in it): hair that reaches the scalp by itself needs
    no guide. returns : (Strands, each starting at its root; the candidates kept, (K,) indices)"""
    if len(cand) == 0:
        return Strands.empty(), np.zeros(0, np.int64)
    first = cand.points[cand.offsets[:-1]].astype(np.float64)
    dist, nbr = tree.query(first, k=1)
    keep = np.flatnonzero(dist <= radius)
    if keep.size == 0:
        return Strands.empty(), keep
    pieces, joins = [], []
    for k in keep:
        root, body = roots[nbr[k]], cand.strand(k).astype(np.float64)
        if dist[k] < 1e-9:  # it starts on the root
            body = body[1:]
        n = int(np.ceil(dist[k] / step))
        t = np.arange(1, n)[:, None] / n
        pieces.append(np.concatenate([root[None], root + t * (body[0] - root), body]))
        joins.append(np.r_[False, np.ones(n - 1 + len(body), bool)])  # the seed may lie in the bust
    return _keep_out(vol, collider, Strands.from_list(pieces), np.concatenate(joins)), keep


class _Nearest:
    """Every other vertex of the good strands in a tree, to attach candidates to the nearest."""

    def __init__(self, good: Strands):
        local = np.arange(good.n_points) - good.offsets[:-1][good.strand_index]
        self.vid = np.flatnonzero(local % 2 == 0)
        self.good = good
        self.points = good.points.astype(np.float64)  # once, for every round's tangents
        self.tree = cKDTree(good.points[self.vid])

    def attach(self, cand: Strands, radius: float, angle: float, low: int = 1):
        """For each candidate, whether its root-side end (first vertex) lies within ``radius`` of a
        good vertex whose tangent is within ``angle`` degrees of the candidate's there, and which
        is its nearest and ``low`` or more from its strand's root (a nearer vertex near a root
        rules the candidate out: it lies by the scalp, where attaching sends it out of the crown);
        returns (hit (C,) bool, that vertex's strand (C,), its index in the strand (C,))."""
        C = len(cand)
        none = np.zeros(C, bool), np.zeros(C, np.int64), np.zeros(C, np.int64)
        if C == 0 or len(self.vid) == 0:
            return none
        cp = cand.points.astype(np.float64)
        first, last = cand.offsets[:-1], cand.offsets[1:] - 1
        dist, k = self.tree.query(cp[first], k=1, distance_upper_bound=radius)
        hit = np.isfinite(dist)
        gi = self.vid[np.where(hit, k, 0)]
        g = self.good
        sid = g.strand_index[gi]
        j = gi - g.offsets[sid]
        tc = vertex_tangents(cp, first, first, last)
        tg = vertex_tangents(self.points, gi, g.offsets[sid], g.offsets[sid + 1] - 1)
        hit &= (np.einsum("ij,ij->i", tc, tg) >= np.cos(np.radians(angle))) & (j >= max(1, low))
        return hit, sid, j


def _subdivide(strands: Strands, flags: np.ndarray, longest: float) -> tuple[Strands, np.ndarray]:
    """Segments longer than ``longest`` cut into equal pieces no longer than it, and the
    vertices' ``flags`` (N,) bool, True for the inserted ones. A connection whose join lies a
    guide vertex or two from the root jumped straight from the root to the candidate (up to
    ``connect_radius`` plus ``match_radius``): a spike; cut, it bends with the bust."""
    p = strands.points.astype(np.float64)
    if len(p) < 2:
        return strands, flags
    length = np.linalg.norm(np.diff(p, axis=0), axis=1)
    pieces = np.ones(len(p), np.int64)
    long_ = strands.segment_mask & (length > longest)
    pieces[:-1][long_] = np.ceil(length[long_] / longest).astype(np.int64)
    if not long_.any():
        return strands, flags
    src = np.repeat(np.arange(len(p)), pieces)
    j = np.arange(len(src)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t = (j / pieces[src])[:, None]
    out = p[src] + t * (p[np.minimum(src + 1, len(p) - 1)] - p[src])
    counts = np.add.reduceat(pieces, strands.offsets[:-1])
    new = Strands(out, np.concatenate([[0], np.cumsum(counts)]))
    return new, np.where(j == 0, np.asarray(flags, bool)[src], True)


def settle(vol, collider, strands: Strands, guided: np.ndarray, longest: float, rounds: int = 2) -> Strands:
    """Connected strands with no segment longer than ``longest`` (:func:`_subdivide`) and their
    ``guided`` vertices (N,) bool out of the bust (:func:`_keep_out`): pushing a displaced
    vertex out can stretch its segments (by up to a few cells where the guide crossed the
    head), so twice."""
    for _ in range(rounds):
        strands, guided = _subdivide(strands, guided, longest)
        strands = _keep_out(vol, collider, strands, guided)
    return strands


def _keep_out(vol, collider, strands: Strands, guided: np.ndarray) -> Strands:
    """Push the displaced guide vertices (N,) bool that came closer than the collider's offset out.

    The candidates' own vertices were grown with the collider already; roots stay.
    """
    if collider is None or not guided.any():
        return strands
    rows = np.flatnonzero(guided)
    vals, _ = vol.sample(np.ascontiguousarray(strands.points[rows].T))
    low = rows[vals[3] < collider.offset + vol.sdf_slack]
    if low.size == 0:
        return strands
    p = strands.points.astype(np.float64)
    p[low] = collider.push(p[low].T).T
    return strands.with_points(p)
