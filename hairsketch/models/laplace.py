"""Baseline (i) of the paper's Table 3: stroke directions diffused over the mask.

The dense map solves the Laplace equation ``lap(u) = 0`` on the mask pixels
for each of the two components, with the stroke pixels as Dirichlet
constraints (their sketch value) and natural (Neumann) boundaries at the
mask's edge: a pixel couples only to its 4-neighbours inside the mask. A
tiny screening term keeps the system regular, so mask regions no stroke
reaches come out zero rather than undefined. The result is normalized to
unit vectors, like the true maps.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["diffuse_strokes"]


def diffuse_strokes(sketch: np.ndarray, mask: np.ndarray, screen: float = 1e-6) -> np.ndarray:
    """sketch : (2, H, W) stroke directions (zero off the strokes); mask : (H, W) bool.

    Returns (2, H, W) float32, unit vectors on the mask (zero where no stroke
    reaches or the diffused vectors cancel), zero outside it.
    """
    sketch = np.asarray(sketch, np.float32)
    mask = np.asarray(mask, bool)
    if sketch.ndim != 3 or sketch.shape[0] != 2 or sketch.shape[1:] != mask.shape:
        raise ValueError(f"diffuse_strokes: sketch {sketch.shape} and mask {mask.shape} do not fit")
    out = np.zeros_like(sketch)
    fixed = mask & (np.abs(sketch).sum(0) > 0)
    if not fixed.any():
        return out
    free = mask & ~fixed
    h, w = mask.shape
    ids = -np.ones((h, w), np.int64)
    ids[free] = np.arange(int(free.sum()))
    n = int(free.sum())
    out[:, fixed] = sketch[:, fixed]
    if n:
        rows, cols, vals = [], [], []
        rhs = np.zeros((n, 2), np.float64)
        deg = np.zeros(n)
        fy, fx = np.nonzero(free)
        me = ids[fy, fx]
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            y, x = fy + dy, fx + dx
            inside = (y >= 0) & (y < h) & (x >= 0) & (x < w)
            y, x, m = y[inside], x[inside], me[inside]
            nb_free, nb_fixed = free[y, x], fixed[y, x]
            deg[m[nb_free | nb_fixed]] += 1
            rows.append(m[nb_free])
            cols.append(ids[y[nb_free], x[nb_free]])
            vals.append(-np.ones(int(nb_free.sum())))
            np.add.at(rhs, m[nb_fixed], sketch[:, y[nb_fixed], x[nb_fixed]].T)
        a = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
        ) + sp.diags(deg + screen)
        u = spla.factorized(a.tocsc())
        out[0, free] = u(rhs[:, 0])
        out[1, free] = u(rhs[:, 1])
    length = np.sqrt((out**2).sum(0))
    good = mask & (length > 1e-6)
    out[:, good] /= length[good]
    out[:, ~good] = 0.0
    return out
