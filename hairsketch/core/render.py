"""A CPU renderer for pictures of hair on the bust (previews, docs, contact sheets).

Deterministic numpy code; the GL viewer of the app is separate. Strands are
drawn as one-pixel lines at ``supersample`` times the output size and box
filtered down, shaded with Kajiya-Kay tangent lighting and a soft
self-shadow from an opacity map seen from the light. The bust is Lambert
shaded. Both share one z-buffer, so hair behind the head is hidden.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hairsketch.core.frame import FULL, Box, View
from hairsketch.core.strands import Strands

__all__ = ["RenderConfig", "render"]


@dataclass(frozen=True)
class RenderConfig:
    """How a picture is drawn."""

    size: int = 512
    """Output side in pixels (the image covers the box's x-y face)."""
    supersample: int = 2
    """Lines are drawn at ``size * supersample`` and box filtered down."""
    background: tuple[float, float, float] = (0.035, 0.04, 0.05)
    """Linear RGB behind everything."""
    bust_color: tuple[float, float, float] = (0.42, 0.40, 0.38)
    """Albedo of the bust."""
    light: tuple[float, float, float] = (0.35, 0.75, 0.55)
    """Direction toward the key light, in view space (camera looks along -z)."""
    shadow: float = 0.75
    """Strength of hair self-shadowing, 0 turns it off."""
    shadow_depth: float = 0.02
    """World distance into the hair over which light falls to ``1 - shadow``."""
    specular: float = 0.16
    """Strength of the primary (white) highlight."""
    shininess: float = 60.0
    """Kajiya-Kay specular exponent."""
    color_jitter: float = 0.12
    """Per-strand random brightness variation (fraction)."""
    tip_lighten: float = 0.18
    """Root-to-tip gradient: tips are this much lighter."""
    strand_px: float = 1.0
    """Strand footprint width in output pixels (drawn as a square of that side)."""
    scalp_tint: float = 0.8
    """How far the bust's scalp takes the hair's mean color (hides gaps between roots)."""


def render(
    strands: Strands | None,
    bust=None,
    view: View = View(),
    config: RenderConfig = RenderConfig(),
    box: Box = FULL,
) -> np.ndarray:
    """Draw strands (and the bust) as seen from ``view``.

    strands : Strands in the canonical frame, or None
    bust : an object with ``vertices (V, 3)`` and ``faces (F, 3)``, or None
    returns : (size, size, 3) uint8 sRGB
    """
    s = config.size * config.supersample
    rgb = np.empty((s, s, 3), np.float32)
    rgb[:] = _background(s, config.background)
    zbuf = np.full((s, s), -np.inf)
    light = np.asarray(config.light, np.float64)
    light /= np.linalg.norm(light)
    if bust is not None:
        hair_color = None
        if strands is not None and len(strands) and config.scalp_tint > 0:
            hair_color = strands.strand_colors.mean(axis=0)
        _draw_bust(rgb, zbuf, bust, view, config, box, light, hair_color)
    if strands is not None and len(strands):
        _draw_hair(rgb, zbuf, strands.rotated(view, box), config, box, light)
    f = config.supersample
    small = rgb.reshape(config.size, f, config.size, f, 3).mean(axis=(1, 3))
    return _to_srgb(small)


def _background(s: int, color) -> np.ndarray:
    ramp = np.linspace(1.15, 0.8, s, dtype=np.float32)[:, None, None]
    return np.asarray(color, np.float32)[None, None, :] * ramp


def _draw_bust(rgb, zbuf, bust, view, config, box, light, hair_color=None):
    from hairsketch.core.zbuffer import rasterize_mesh

    verts = view.apply(np.asarray(bust.vertices, np.float64), box)
    faces = np.asarray(bust.faces, np.int64)
    z, face_id, bary = rasterize_mesh(verts, faces, rgb.shape[0], box)
    hit = face_id >= 0
    if not hit.any():
        return
    normals = view.apply_dirs(_vertex_normals(verts, faces, bust))
    tri = faces[face_id[hit]]
    n = np.einsum("pk,pkj->pj", bary[hit], normals[tri])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    fill = np.array([-0.6, 0.1, 0.5])
    fill /= np.linalg.norm(fill)
    lam = 0.22 + 0.7 * np.clip(n @ light, 0, None) + 0.18 * np.clip(n @ fill, 0, None)
    rim = 0.12 * (1.0 - np.clip(n[:, 2], 0, 1)) ** 3
    albedo = np.broadcast_to(np.asarray(config.bust_color, np.float64), (lam.size, 3))
    if hair_color is not None and hasattr(bust, "is_scalp"):
        xy = box.pixel_centers(rgb.shape[0])[hit]
        world = view.unapply(np.column_stack([xy, z[hit]]), box)
        scalp = np.asarray(bust.is_scalp(world), bool)
        tint = np.asarray(hair_color, np.float64) * 0.6
        albedo = np.where(scalp[:, None], albedo + config.scalp_tint * (tint - albedo), albedo)
    rgb[hit] = (albedo * lam[:, None] + rim[:, None]).astype(np.float32)
    zbuf[hit] = z[hit]


def _vertex_normals(verts, faces, bust):
    given = getattr(bust, "vertex_normals", None)
    if given is not None and len(given) == len(verts):
        return np.asarray(given, np.float64)
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    fn = np.cross(b - a, c - a)
    vn = np.zeros_like(verts)
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)


def _line_samples(strands: Strands, box: Box, size: int, step_px: float = 0.6):
    """Dense samples along every segment: pixel (u, v), world z, segment index."""
    a, b = strands.segments
    a = a.astype(np.float64)
    b = b.astype(np.float64)
    pa, pb = box.world_to_pixel(a, size), box.world_to_pixel(b, size)
    # only the part of a segment over the image is sampled (a margin of 2 px): strands far outside
    # (another frame, centimetres) cost nothing, however long their segments in pixels
    from hairsketch.core.sketch import _clip_segments

    t0, t1 = _clip_segments(pa + 2.0, pb - pa, size + 4, size + 4)
    t0, t1 = np.clip(t0, 0.0, 1.0), np.clip(t1, 0.0, 1.0)
    span = np.where(t1 > t0, t1 - t0, 0.0)
    n = np.ceil(np.linalg.norm(pb - pa, axis=1) * span / step_px).astype(np.int64)
    n = np.where(t1 >= t0, np.maximum(n, 1), 0)
    seg = np.repeat(np.arange(len(a)), n)
    start = np.repeat(np.cumsum(n) - n, n)
    t = t0[seg] + span[seg] * (np.arange(seg.size) - start + 0.5) / np.maximum(n[seg], 1)
    uv = pa[seg] + (pb - pa)[seg] * t[:, None]
    z = a[seg, 2] + (b - a)[seg, 2] * t
    return uv, z, seg, t


def _front_most(pix: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Indices of the largest-z sample per pixel (ties broken by order)."""
    order = np.lexsort((z, pix))
    p = pix[order]
    last = np.ones(p.size, bool)
    last[:-1] = p[1:] != p[:-1]
    return order[last]


def _draw_hair(rgb, zbuf, strands: Strands, config: RenderConfig, box: Box, light):
    s = rgb.shape[0]
    uv, z, seg, t = _line_samples(strands, box, s)
    k = max(1, int(round(config.strand_px * config.supersample)))
    if k > 1:  # a k x k footprint: repeat every sample at the k*k offsets
        grid = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
        off = np.stack(grid, -1).reshape(-1, 2) - (k - 1) / 2
        uv = (uv[:, None, :] + off[None]).reshape(-1, 2)
        z, seg, t = (np.repeat(a, k * k) for a in (z, seg, t))
    iu, iv = np.floor(uv[:, 0]).astype(np.int64), np.floor(uv[:, 1]).astype(np.int64)
    ok = (iu >= 0) & (iu < s) & (iv >= 0) & (iv < s)
    pix = iv * s + iu
    ok[ok] &= z[ok] > zbuf.ravel()[pix[ok]]
    idx = np.nonzero(ok)[0]
    if idx.size == 0:
        return
    front = idx[_front_most(pix[idx], z[idx])]

    # per-segment attributes for the winning samples only
    a, b = strands.segments
    seg_w = seg[front]
    tang = (b[seg_w] - a[seg_w]).astype(np.float64)
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-12)
    strand_of_seg = strands.strand_index[:-1][strands.segment_mask]
    sid = strand_of_seg[seg_w]
    frac = _segment_fraction(strands)[seg_w] + t[front] * 0.0

    if strands.per_vertex_colors:  # interpolated along the segment
        start = np.flatnonzero(strands.segment_mask)[seg_w]
        c, tt = strands.colors.astype(np.float64), t[front][:, None]
        base = c[start] * (1.0 - tt) + c[start + 1] * tt
    else:
        base = strands.colors[sid].astype(np.float64)
    jitter = 1.0 + config.color_jitter * (_hash01(sid) * 2.0 - 1.0)
    base = base * jitter[:, None] * (1.0 + config.tip_lighten * frac)[:, None]

    view_dir = np.array([0.0, 0.0, 1.0])
    half = light + view_dir
    half /= np.linalg.norm(half)
    tl = tang @ light
    th = tang @ half
    diffuse = np.sqrt(np.clip(1.0 - tl**2, 0, 1))
    spec1 = np.sqrt(np.clip(1.0 - th**2, 0, 1)) ** config.shininess
    # secondary, coloured highlight shifted toward the root (a cheap Marschner TRT lobe)
    th2 = np.clip(th + 0.25, -1, 1)
    spec2 = np.sqrt(np.clip(1.0 - th2**2, 0, 1)) ** (config.shininess * 0.4)

    shade = _self_shadow(strands, front, seg, z, uv, s, light, config, box)
    color = base * (0.25 + 0.85 * diffuse * shade)[:, None]
    color += (config.specular * spec1 * shade)[:, None]
    color += (0.5 * config.specular * spec2 * shade)[:, None] * base * 2.0
    p = pix[front]
    rgb.reshape(-1, 3)[p] = color.astype(np.float32)
    zbuf.ravel()[p] = z[front]


def _segment_fraction(strands: Strands) -> np.ndarray:
    """(M,) float64 root-to-tip position (0..1) of each segment's start vertex."""
    length = np.maximum(strands.lengths, 1e-12)
    f = strands.arclength / length[strands.strand_index]
    return f[:-1][strands.segment_mask]


def _self_shadow(strands, front, seg, z, uv, s, light, config, box):
    """Opacity-map shadowing: hair deeper than the first hair seen from the light is darker."""
    if config.shadow <= 0:
        return np.ones(front.size)
    # light-space coordinates of the winning samples and of all segment midpoints
    a, b = strands.segments
    mid = 0.5 * (a + b).astype(np.float64)
    up = np.array([0.0, 1.0, 0.0]) if abs(light[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ex = np.cross(up, light)
    ex /= np.linalg.norm(ex)
    ey = np.cross(light, ex)
    res = 96
    lx, ly, lz = mid @ ex, mid @ ey, mid @ light
    lo = np.array([lx.min(), ly.min()])
    span = max(lx.max() - lo[0], ly.max() - lo[1], 1e-9) * 1.0001
    ci = np.clip(((np.stack([lx, ly], 1) - lo) / span * res).astype(np.int64), 0, res - 1)
    key = ci[:, 1] * res + ci[:, 0]
    first = np.full(res * res, -np.inf)
    np.maximum.at(first, key, lz)
    # the winning samples: their world point from pixel + z
    xy = box.pixel_to_world_xy(uv[front], s)
    pts = np.column_stack([xy, z[front]])
    px, py, pz = pts @ ex, pts @ ey, pts @ light
    cj = np.clip(((np.stack([px, py], 1) - lo) / span * res).astype(np.int64), 0, res - 1)
    depth_in = np.clip(first[cj[:, 1] * res + cj[:, 0]] - pz, 0, None)
    depth_in = np.where(np.isfinite(depth_in), depth_in, 0.0)
    return 1.0 - config.shadow * (1.0 - np.exp(-depth_in / config.shadow_depth))


def _hash01(i: np.ndarray) -> np.ndarray:
    """A deterministic pseudo-random number in [0, 1) per integer."""
    x = (np.asarray(i, np.uint64) * np.uint64(2654435761)) % np.uint64(2**32)
    x ^= x >> np.uint64(13)
    x = (x * np.uint64(1274126177)) % np.uint64(2**32)
    return (x % np.uint64(65536)).astype(np.float64) / 65536.0


def _to_srgb(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0, 1)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.round(srgb * 255).astype(np.uint8)
