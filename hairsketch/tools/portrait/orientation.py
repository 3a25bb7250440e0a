"""Dense hair orientation from a photo: a Gabor filter bank, refinement, and the root-to-tip sign.

**Filters** (Paris et al. 2004; Chai et al. 2012): the grey image is first
contrast-normalized locally (:func:`_normalize`); then :data:`N_ORIENTATIONS`
even Gabor kernels ``K_t(a, n) = exp(-(a^2 / s_a^2 + n^2 / s_n^2) / 2)
cos(2 pi n / lambda)`` (``a`` along the strand direction ``t``, ``n`` across
it; zero mean), applied to the grey image. Each pixel takes the orientation
of the largest absolute response, and the confidence of Paris et al.,
``w = sqrt(sum_t d(t, t*) (F(t) - F(t*))^2)`` with ``d`` the angle between
orientations in radians: peaked responses are confident, flat ones not.

**Refinement** (Chai et al. 2012): the filter bank is run again on the
confidence map itself (scaled to [0, 1]), ``passes`` times (default 1); the
strand structure stands out in it, and isolated noise does not. A pixel takes
the pass's orientation where the pass is more confident than what it had (a
flat confidence map, as on perfect stripes, changes nothing). Last, the
angles are smoothed as double-angle vectors weighted by the confidence
(Gaussian, :data:`SMOOTH_SIGMA` pixels).

**Downsampling** to the networks' 128 px map: double-angle vectors
``w (cos 2t, sin 2t)`` averaged over each block of pixels inside the mask
(orientations are undirected, so opposite directions add up, not cancel).

**Sign** (:func:`propagate_sign`): the networks need root-to-tip directions.
The rule: hair grows from the scalp outward and downward. Mask pixels are
visited in order of their distance from the *crown point* ``c`` (the top of
the bust's scalp in the view). A pixel takes the sign that agrees with the
confidence-weighted mean direction of its already-signed neighbours within
:data:`SIGN_RADIUS` pixels; when there is none, or the mean is nearly
perpendicular, it takes the sign whose direction ``d`` (image axes, v down)
points away from ``c`` and down: ``d . ((p - c) / |p - c| + (0, 0.5)) > 0``.
Hair pulled up (buns, ponytails tied high, mohawks) breaks the rule; there the
user's strokes decide (:func:`sign_from_strokes`): every mask pixel within
:data:`STROKE_SIGN_RADIUS` of a stroke takes the sign of the nearest stroke
pixel's tangent.
"""

from __future__ import annotations

import functools

import numpy as np

from hairsketch.tools.portrait import require

__all__ = [
    "N_ORIENTATIONS",
    "SIGN_RADIUS",
    "gabor_bank",
    "gabor_orientation",
    "downsample_orientation",
    "propagate_sign",
    "sign_from_strokes",
    "STROKE_SIGN_RADIUS",
    "crown_point",
    "undirected_to_world",
]

#: Orientations of the filter bank over 180 degrees.
N_ORIENTATIONS = 24
#: Neighbours within this many pixels vote on a pixel's sign.
SIGN_RADIUS = 2
#: Where the outward-and-down rule's dot product is at least this, it decides alone.
CLEAR = 0.5
#: The window of the local contrast normalization (Gaussian sigma, pixels).
CONTRAST_SIGMA = 6.0
#: Added to the local standard deviation (grey in [0, 1]): contrast below this is noise.
NOISE_FLOOR = 0.05
#: The final confidence-weighted smoothing of the angles, pixels (Gaussian sigma).
SMOOTH_SIGMA = 1.5


@functools.cache
def gabor_bank(
    n: int = N_ORIENTATIONS, wavelength: float = 4.0, sigma_across: float = 1.8, sigma_along: float = 3.0
) -> np.ndarray:
    """(n, k, k) float32 zero-mean Gabor kernels; kernel ``i`` responds to strands at angle
    ``pi i / n`` (image axes: u right, v down, angle from +u toward +v)."""
    r = int(np.ceil(3 * max(sigma_across, sigma_along)))
    v, u = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float64)
    out = []
    for t in np.pi * np.arange(n) / n:
        a = u * np.cos(t) + v * np.sin(t)
        c = -u * np.sin(t) + v * np.cos(t)
        k = np.exp(-0.5 * (a**2 / sigma_along**2 + c**2 / sigma_across**2)) * np.cos(
            2 * np.pi * c / wavelength
        )
        k -= k.mean()
        out.append(k / np.abs(k).sum())
    return np.stack(out).astype(np.float32)


def _responses(image: np.ndarray, bank: np.ndarray) -> np.ndarray:
    cv2 = require("cv2")
    src = np.ascontiguousarray(image, np.float32)
    return np.stack([np.abs(cv2.filter2D(src, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)) for k in bank])


def _peak(resp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = resp.shape[0]
    best = resp.argmax(0)
    top = np.take_along_axis(resp, best[None], 0)[0]
    i = np.arange(n)[:, None, None]
    d = np.abs(i - best[None])
    d = (np.minimum(d, n - d) * np.float32(np.pi / n)).astype(np.float32)  # angle between orientations
    diff = resp - top[None]
    conf = np.sqrt(np.einsum("ijk,ijk->jk", d, diff * diff))
    return (best * np.float32(np.pi / n)).astype(np.float32), conf.astype(np.float32)


def gabor_orientation(
    rgb: np.ndarray, passes: int = 1, n: int = N_ORIENTATIONS
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel undirected strand angle and confidence of an image (module doc).

    rgb : (H, W, 3) uint8 or (H, W) float grey
    returns : angle (H, W) float32 in [0, pi), image axes (u right, v down);
      confidence (H, W) float32 in [0, 1] (divided by its 99th percentile, clipped)
    """
    if n < 24:
        raise ValueError(f"the filter bank needs at least 24 orientations, got {n}")
    a = np.asarray(rgb)
    grey = a.astype(np.float32) @ np.float32([0.299, 0.587, 0.114]) / 255.0 if a.ndim == 3 else a
    grey = _normalize(np.asarray(grey, np.float32))
    bank = gabor_bank(n)
    angle, conf = _peak(_responses(grey, bank))
    for _ in range(max(0, int(passes))):
        a2, c2 = _peak(_responses(conf / max(float(conf.max()), 1e-6), bank))
        better = c2 > conf
        angle, conf = np.where(better, a2, angle), np.where(better, c2, conf)
    angle = _smooth(angle, conf, SMOOTH_SIGMA)
    scale = float(np.percentile(conf, 99)) if conf.size else 1.0
    return angle, np.clip(conf / max(scale, 1e-9), 0.0, 1.0).astype(np.float32)


def _normalize(grey: np.ndarray) -> np.ndarray:
    """Local contrast normalization: ``(g - mean) / (std + NOISE_FLOOR)`` over a Gaussian window
    of :data:`CONTRAST_SIGMA` px, so that dark hair's strands count as much as blonde's."""
    cv2 = require("cv2")

    def blur(x):
        return cv2.GaussianBlur(x, (0, 0), CONTRAST_SIGMA, borderType=cv2.BORDER_REFLECT)

    mean = blur(grey)
    std = np.sqrt(np.maximum(blur(grey * grey) - mean * mean, 0.0))
    return ((grey - mean) / (std + NOISE_FLOOR)).astype(np.float32)


def _smooth(angle: np.ndarray, weight: np.ndarray, sigma: float) -> np.ndarray:
    """Confidence-weighted Gaussian smoothing of undirected angles (double-angle vectors)."""
    cv2 = require("cv2")
    c = (weight * np.cos(2 * angle)).astype(np.float32)
    s = (weight * np.sin(2 * angle)).astype(np.float32)
    c, s = (cv2.GaussianBlur(x, (0, 0), sigma, borderType=cv2.BORDER_REFLECT) for x in (c, s))
    return ((0.5 * np.arctan2(s, c)) % np.pi).astype(np.float32)


def downsample_orientation(
    angle: np.ndarray, confidence: np.ndarray, mask: np.ndarray, size: int
) -> tuple[np.ndarray, np.ndarray]:
    """Block-average undirected orientations to ``size`` px (module doc).

    angle, confidence : (S, S) with ``S`` a multiple of ``size``; mask : (S, S) bool
    returns : angle (size, size) float32 in [0, pi), strength (size, size) float32 in [0, 1]
      (the length of the mean double-angle vector: 1 where the block agrees, 0 off the mask)
    """
    s = angle.shape[0]
    k = s // size
    if k * size != s or angle.shape != (s, s):
        raise ValueError(f"downsample_orientation: a {angle.shape} map does not tile {size} px")
    w = np.where(mask, confidence, 0.0).astype(np.float64) + 1e-6 * mask
    c, si = w * np.cos(2 * angle), w * np.sin(2 * angle)

    def block(x):
        return x.reshape(size, k, size, k).sum((1, 3))

    cb, sb, wb = block(c), block(si), block(w)
    out = (0.5 * np.arctan2(sb, cb)) % np.pi
    strength = np.where(wb > 0, np.hypot(cb, sb) / np.maximum(wb, 1e-12), 0.0)
    return out.astype(np.float32), strength.astype(np.float32)


def crown_point(view=None, size: int = 128) -> np.ndarray:
    """(2,) pixel ``(u, v)`` of the top of the bust's scalp in ``view`` at ``size`` px."""
    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import FULL, View

    view = view or View()
    roots, _ = Bust.default().scalp_roots(2000, 0)
    p = view.apply(roots.astype(np.float64))
    top = p[np.argmax(p[:, 1])]
    return FULL.world_to_pixel(top, size)


def propagate_sign(angle: np.ndarray, weight: np.ndarray, mask: np.ndarray, crown: np.ndarray) -> np.ndarray:
    """Root-to-tip directions from undirected angles (module doc: the sign rule).

    angle : (S, S) undirected angle in image axes; weight : (S, S) confidence; mask : (S, S) bool
    crown : (2,) pixel (u, v) of the crown point
    returns : (2, S, S) float32 unit directions in image axes ``(du, dv)``, zero off the mask
    """
    s = angle.shape[0]
    d = np.stack([np.cos(angle), np.sin(angle)]).astype(np.float64)
    out = np.zeros((2, s, s), np.float64)
    mask = np.asarray(mask, bool)
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return out.astype(np.float32)
    cu, cv = float(crown[0]), float(crown[1])
    pu, pv = cols + 0.5 - cu, rows + 0.5 - cv
    dist = np.hypot(pu, pv)
    order = np.argsort(dist, kind="stable")
    ref_u = pu / np.maximum(dist, 1e-6)
    ref_v = pv / np.maximum(dist, 1e-6) + 0.5
    w = np.asarray(weight, np.float64) + 1e-3
    done = np.zeros((s, s), bool)
    r = SIGN_RADIUS
    for i in order:
        y, x = rows[i], cols[i]
        du, dv = d[0, y, x], d[1, y, x]
        y0, y1, x0, x1 = max(0, y - r), min(s, y + r + 1), max(0, x - r), min(s, x + r + 1)
        nb = done[y0:y1, x0:x1]
        vote = du * ref_u[i] + dv * ref_v[i]
        if abs(vote) < CLEAR and nb.any():
            ww = w[y0:y1, x0:x1][nb]
            mu = (out[0, y0:y1, x0:x1][nb] * ww).sum()
            mv = (out[1, y0:y1, x0:x1][nb] * ww).sum()
            near = (du * mu + dv * mv) / max(ww.sum(), 1e-12)
            vote = near if abs(near) > abs(vote) else vote
        sign = 1.0 if vote >= 0 else -1.0
        out[0, y, x], out[1, y, x] = sign * du, sign * dv
        done[y, x] = True
    return out.astype(np.float32)


#: Mask pixels (128 px map) within this distance of a stroke take their sign from it.
STROKE_SIGN_RADIUS = 16.0


def sign_from_strokes(
    orientation: np.ndarray, sketch_map: np.ndarray, mask: np.ndarray, radius: float = STROKE_SIGN_RADIUS
) -> np.ndarray:
    """(2, S, S) float32: the root-to-tip map ``orientation`` (world x, y-up) with the sign of
    each ``mask`` pixel within ``radius`` px of a stroke pixel of ``sketch_map`` (2, S, S, the
    strokes' unit tangents, zero elsewhere) made to agree with the nearest stroke pixel's
    tangent: the strokes decide the sign where the crown rule only guesses."""
    from scipy.ndimage import distance_transform_edt

    o = np.asarray(orientation, np.float32)
    sm = np.asarray(sketch_map, np.float32)
    on = np.abs(sm).sum(0) > 0
    if not on.any():
        return o.copy()
    dist, (iy, ix) = distance_transform_edt(~on, return_indices=True)
    nearest = sm[:, iy, ix]
    flip = (dist <= radius) & np.asarray(mask, bool) & ((o * nearest).sum(0) < 0)
    return np.where(flip, -o, o).astype(np.float32)


def undirected_to_world(directions: np.ndarray) -> np.ndarray:
    """(2, S, S) image-axis directions ``(du, dv)`` -> world ``(x, y-up)``, the networks' maps."""
    return np.stack([directions[0], -directions[1]]).astype(np.float32)
