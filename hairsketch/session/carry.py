"""What an ``edit`` (the V2VNet Update) carries onto the strands it regrows: the cuts, trims and
curls since the last ``build``.

An Update regrows every strand from a field. The field's voxels hold the hair's volume and flow,
not a scissor line a fraction of a cell wide or a 6 mm curl, and V2VNet and growth fill the far
layers back in: a bob cut at the chin and updated from the side came back 93% as long below the
cut line (docs/MODELS.md). So the state keeps, in order, the shape edits in effect since the
last build (``State.carried``, folded from the log: nothing new is stored in a session), and the
edit does them again on the regrown strands:

* a **cut** or **trim**: the same stroke or lasso in the same view and image frame, on the
  regrown hair; except that a strand whose part the cut would remove reaches into what the
  Update's own sketch *added* (its drawn mask beyond the hair's silhouette in that view, the
  region the user asked to fill) keeps it: the newer sketch wins where they disagree. A cut
  that crosses nothing of the regrown hair changes nothing;
* a **curl**: the same settings, on the regrown strands whose nearest root in the hair before
  the edit is one that curl curled (a curl keeps its roots, so they name its strands).

The recorded outputs of the edit are the strands after all this, so ``apply`` (undo, redo,
loading) does no work beyond re-mapping the curls' roots (:func:`carried_onto`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from hairsketch.core.frame import View
from hairsketch.core.strands import Strands
from hairsketch.tools.errors import ToolError

__all__ = ["Carried", "carried_onto", "curled", "redo_edits"]

#: (kind, params with the view and image size resolved, roots of the curled strands or None).
Carried = tuple[tuple[str, dict, "np.ndarray | None"], ...]


def curled(roots: np.ndarray, before: Strands, grown: Strands) -> np.ndarray:
    """(S,) bool over ``grown``: the strands whose nearest root in ``before`` is one of ``roots``
    (K, 3), the roots a curl curled."""
    sel = np.zeros(len(grown), bool)
    if len(roots) == 0 or len(grown) == 0 or len(before) == 0:
        return sel
    old = before.roots.astype(np.float64)
    nearest = old[cKDTree(old).query(grown.roots.astype(np.float64))[1]]
    return cKDTree(np.asarray(roots, np.float64)).query(nearest)[0] <= 1e-7


def carried_onto(carried: Carried, before: Strands, after: Strands) -> Carried:
    """``carried`` after an edit turned ``before`` into ``after``: each curl's roots become those of
    the strands it curled again."""
    return tuple(
        (
            kind,
            params,
            None if roots is None else np.array(after.roots[curled(roots, before, after)], np.float32),
        )
        for kind, params, roots in carried
    )


def redo_edits(
    carried: Carried, before: Strands, grown: Strands, view: View, added: np.ndarray | None
) -> Strands:
    """``grown`` (an edit's regrown hair, world frame) with the ``carried`` edits done again, in
    order (module doc). ``before``: the hair the edit started from; ``view``, ``added`` (S, S)
    bool: the edit's view and the region its sketch added there (None: nothing)."""
    from hairsketch.session.tool_ops import curl_with

    for kind, params, roots in carried:
        if kind == "curl":
            sel = curled(roots, before, grown)
            if sel.any():
                grown = curl_with(grown, params, sel)
        else:
            grown = _cut_again(grown, kind, params, view, added)
    return grown


def _cut_again(strands: Strands, kind: str, params: dict, view: View, added: np.ndarray | None) -> Strands:
    from hairsketch.session.tool_ops import cut_with
    from hairsketch.tools.cut import apply_cut
    from hairsketch.tools.project import mask_lookup, project_points

    if len(strands) == 0:
        return strands
    try:
        res = cut_with(strands, kind, params, View.from_dict(params["view"]), tuple(params["image_size"]))
    except ToolError:  # the stroke or lasso misses the regrown hair: nothing to cut
        return strands
    keep, idx, t = np.array(res.keep, np.int64), np.asarray(res.cut_index, np.int64), np.asarray(res.cut_t)
    if added is not None and added.any():
        local = np.arange(strands.n_points) - strands.offsets[strands.strand_index]
        gone = np.flatnonzero(local >= keep[strands.strand_index])  # what the cut removes (and moves)
        xy = project_points(strands.points[gone], view, added.shape[::-1], with_depth=False)[0]
        wanted = np.unique(strands.strand_index[gone[mask_lookup(added, xy)]])
        if wanted.size:  # the Update's sketch asked for hair there: those strands stay whole
            keep[wanted] = strands.counts[wanted]
            stays = ~np.isin(idx, wanted)
            idx, t = idx[stays], t[stays]
    return apply_cut(strands, keep, idx, t)
