"""The automatic hair mask of an aligned photo: seeded from the face, refined by GrabCut.

A first guess the user corrects with Mask + and Mask -. In the aligned
frame (``S x S`` px, S a multiple of 128), with the face box ``(l, t, r,
b)`` of width ``fw`` and height ``fh`` taken into the frame:

* **skin** (sure background): the middle of the face box, ``u`` in ``l +
  0.2 fw .. r - 0.2 fw``, ``v`` in ``t + 0.25 fh .. b``;
* **hair** (sure foreground): the strip above the forehead, ``u`` in
  ``l + 0.25 fw .. r - 0.25 fw``, ``v`` in ``t - 0.2 fh .. t - 0.05 fh``;
  probably hair: the bust's scalp as seen in the view (the photo is aligned
  to it), and the strongly oriented pixels (orientation confidence at or
  above :data:`ORIENTED`) around the crown and temples, since hair is
  the oriented region (``u`` in ``l - 0.35 fw .. r + 0.35 fw``, ``v`` in
  ``t - 0.6 fh .. t + 0.5 fh``). Only these seed the hair's colour model:
  hair that falls lower is found by its colour;
* **background** (sure): the frame's border (3 %), what the photo does
  not cover, and what lies beyond the hair's reach: more than 1.2 face
  widths beside the face box or a face height above it; everything else is
  probably background.

OpenCV's GrabCut (colour mixture models and a graph cut, 4 iterations, at
256 px) refines the labels. The result keeps the connected regions that
touch the sure hair or the scalp, drops pixels whose locally averaged
confidence is below :data:`FLAT` (flat regions are not hair), and fills
holes.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from hairsketch.core.frame import FULL, View
from hairsketch.tools.portrait import require

__all__ = ["FLAT", "ORIENTED", "GRABCUT_SIDE", "hair_mask", "scalp_region"]

#: Confidence from which a pixel near the face is seeded as probably hair.
ORIENTED = 0.5
#: Pixels whose confidence, averaged over about a face-width / 16, is below this are not hair.
FLAT = 0.08
#: GrabCut runs at this side.
GRABCUT_SIDE = 256


def scalp_region(view: View, size: int) -> np.ndarray:
    """(size, size) bool: the pixels where the bust's scalp is the nearest surface in ``view``."""
    from hairsketch.core.bust import Bust

    bust = Bust.default()
    z = bust.front_z(view, size)
    hit = np.isfinite(z)
    xy = FULL.pixel_centers(size)[hit]
    world = view.unapply(np.column_stack([xy, z[hit]]))
    out = np.zeros((size, size), bool)
    out[hit] = bust.is_scalp(world)
    return out


def _rect(m: np.ndarray, u0, u1, v0, v1, value) -> None:
    s = m.shape[0]
    a, b = int(np.clip(np.floor(v0), 0, s)), int(np.clip(np.ceil(v1), 0, s))
    c, d = int(np.clip(np.floor(u0), 0, s)), int(np.clip(np.ceil(u1), 0, s))
    m[a:b, c:d] = value


def hair_mask(
    rgb: np.ndarray,
    cover: np.ndarray,
    face_box: np.ndarray,
    confidence: np.ndarray,
    view: View = View(),
) -> np.ndarray:
    """The automatic hair mask (module doc).

    rgb : (S, S, 3) uint8 the aligned photo; cover : (S, S) bool the pixels it covers
    face_box : (4,) ``l, t, r, b`` in frame pixels; confidence : (S, S) float in [0, 1]
    returns : (S, S) bool
    """
    cv2 = require("cv2")
    s = rgb.shape[0]
    g = GRABCUT_SIDE
    k = g / s
    l, t, r, b = (np.asarray(face_box, np.float64) * k).tolist()
    fw, fh = r - l, b - t
    small = cv2.resize(rgb, (g, g), interpolation=cv2.INTER_AREA)
    conf = cv2.resize(np.asarray(confidence, np.float32), (g, g), interpolation=cv2.INTER_AREA)
    covered = cv2.resize(np.asarray(cover, np.uint8), (g, g), interpolation=cv2.INTER_NEAREST) > 0
    scalp = scalp_region(view, g)

    labels = np.full((g, g), cv2.GC_PR_BGD, np.uint8)
    crown = np.zeros((g, g), bool)
    _rect(crown, l - 0.35 * fw, r + 0.35 * fw, t - 0.6 * fh, t + 0.5 * fh, True)
    labels[crown & (conf >= ORIENTED)] = cv2.GC_PR_FGD
    labels[scalp] = cv2.GC_PR_FGD
    reach = np.zeros((g, g), bool)
    _rect(reach, l - 1.2 * fw, r + 1.2 * fw, t - 1.0 * fh, g, True)
    labels[~reach] = cv2.GC_BGD
    _rect(labels, l + 0.25 * fw, r - 0.25 * fw, t - 0.2 * fh, t - 0.05 * fh, cv2.GC_FGD)
    _rect(labels, l + 0.2 * fw, r - 0.2 * fw, t + 0.25 * fh, b, cv2.GC_BGD)
    edge = max(1, int(round(0.03 * g)))
    border = np.ones((g, g), bool)
    border[edge:-edge, edge:-edge] = False
    labels[border | ~covered] = cv2.GC_BGD
    sure_hair = labels == cv2.GC_FGD
    if not sure_hair.any() or (labels == cv2.GC_BGD).sum() == 0:
        return np.zeros((s, s), bool)

    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(0)
    cv2.grabCut(np.ascontiguousarray(small), labels, None, bgd, fgd, 4, cv2.GC_INIT_WITH_MASK)
    hair = (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
    local = cv2.blur(conf, (max(3, int(fw / 16) | 1),) * 2)
    hair &= local >= FLAT
    hair = ndimage.binary_opening(hair, iterations=1)
    lab, n = ndimage.label(hair)
    if n:
        keep = np.unique(lab[(sure_hair | scalp) & hair])
        hair = np.isin(lab, keep[keep > 0])
    hair = ndimage.binary_fill_holes(hair)
    big = cv2.resize(hair.astype(np.uint8), (s, s), interpolation=cv2.INTER_LINEAR) > 0
    return big & np.asarray(cover, bool)
