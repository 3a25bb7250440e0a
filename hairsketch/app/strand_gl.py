"""The GPU strand view: camera-facing ribbons with Kajiya-Kay shading, and a shaded bust.

``StrandRenderer`` draws into its own multisampled framebuffer and resolves
it into a plain one that :meth:`StrandRenderer.read` reads back or
:meth:`StrandRenderer.blit` copies to a window. Strands are uploaded once
(four float textures and one strip index buffer, see shaders.py) and drawn
in one call; a frame only sets uniforms. GL only draws here: nothing
it produces feeds the pipeline.

Output pixels are sRGB (the shaders shade in linear RGB, as ``Strands.colors``
are, and apply a 1 / 2.2 gamma).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import moderngl
import numpy as np

from hairsketch.app.camera import OrbitCamera, gl_bytes
from hairsketch.app.shaders import BUST_FS, BUST_VS, STRAND_FS, STRAND_VS, TEX_WIDTH
from hairsketch.core.strands import Strands

__all__ = [
    "StrandStyle",
    "StrandRenderer",
    "bust_occlusion",
    "create_context",
    "lod_steps",
    "prepare_upload",
    "software_gl",
    "strip_indices",
]

LOD_STRANDS = 1200  # strands a level-of-detail frame draws at most (about)
LOD_POINTS = 12000  # strand vertices a level-of-detail frame draws at most (about): every k-th vertex
LOD_WIDEN = 1.5  # a level of detail's ribbons are this many times wider (fewer strands, about the same fill)
LOD_BUST_CELL = 0.008  # world units: the grid cell of the bust's level of detail (58k -> ~24k triangles)
_MISSING = (
    "no OpenGL 3.3 context could be created ({why}); headless rendering needs EGL and Mesa: "
    "apt-get install libegl1 libgl1-mesa-dri (and libglfw3 xvfb for the window)"
)


def create_context() -> moderngl.Context:
    """A standalone (offscreen) GL 3.3+ context: EGL first (headless), then the platform default.

    Raises RuntimeError naming the system packages when neither works.
    """
    errors = []
    for kwargs in ({"backend": "egl"}, {}):
        try:
            ctx = moderngl.create_standalone_context(require=330, **kwargs)
        except Exception as e:  # moderngl raises plain Exception subclasses per backend
            errors.append(f"{kwargs.get('backend', 'default')}: {e}")
            continue
        return ctx
    raise RuntimeError(_MISSING.format(why="; ".join(errors)))


def software_gl(ctx: moderngl.Context) -> bool:
    """Whether ``ctx`` renders on the CPU (Mesa llvmpipe / softpipe, SwiftShader)."""
    name = str(ctx.info.get("GL_RENDERER", "")).lower()
    return any(k in name for k in ("llvmpipe", "softpipe", "swiftshader", "software"))


@dataclass(frozen=True)
class StrandStyle:
    """How strands and bust look; every field has a sensible default."""

    min_px_width: float = 1.4
    """Narrowest ribbon on screen in pixels: thin hair stays visible (MSAA softens it)."""
    taper: float = 0.5
    """Fraction of the width lost at the tip (width * (1 - taper * u^2), u = 0 root .. 1 tip)."""
    jitter: float = 0.12
    """Per-strand random brightness / hue variation (hash of the strand index)."""
    root_darkness: float = 0.45
    """How much darker the root is than the tip (0 = no gradient)."""
    ambient: float = 0.25
    """Ambient term of the strand shading."""
    specular: tuple = (0.2, 80.0, 0.6, 20.0)
    """Primary lobe (white) strength, exponent; secondary lobe strength (times the hair colour), exponent."""
    shift: tuple = (-0.08, 0.12)
    """Tangent shifts of the primary and secondary lobes along the fibre normal."""
    light: tuple = (-0.45, 0.6, 0.66)
    """Key light direction in eye space (toward the light), normalized on use."""
    fill: tuple = (0.6, -0.2, 0.4)
    """Fill light direction in eye space."""
    highlight: tuple = (1.0, 0.42, 0.05, 0.7)
    """Linear RGB of selected strands and how far their colour moves to it (0..1)."""
    bust_color: tuple = (0.2, 0.19, 0.185)
    """Linear RGB of the bust."""
    background: tuple = (0.16, 0.16, 0.17)
    """sRGB clear colour (dark grey)."""


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v)


def _texture_rows(data: np.ndarray) -> np.ndarray:
    """(n, 4) float32 -> (rows, TEX_WIDTH, 4) float32, zero padded."""
    rows = max(1, -(-len(data) // TEX_WIDTH))
    out = np.zeros((rows * TEX_WIDTH, 4), np.float32)
    out[: len(data)] = data
    return out.reshape(rows, TEX_WIDTH, 4)


_MEMO: dict = {}
_MEMO_SIZE = 4  # hairs whose upload arrays are kept (the strand view's and the backdrop's, undo's last)
_MEMO_LOCK = threading.Lock()  # the worker prepares a hair's arrays (prepare_upload) as the UI reads


def _memo(strands: Strands, name: str, make):
    """``make()``, computed once per hair and ``name`` for every renderer that uploads it (the strand
    view and the sketch backdrop share one hair's arrays, which the worker may have computed already,
    :func:`prepare_upload`). A hair is the memory of its points and offsets (a session's Strands
    wraps views of the operation's own read-only arrays), the last few kept alive with their
    entries, so no other array can have their addresses; what it returns is shared: never write
    into it."""
    p, o = strands.points, strands.offsets
    key = (p.ctypes.data, p.shape, p.strides, o.ctypes.data, o.shape, o.strides)
    with _MEMO_LOCK:
        entry = _MEMO.get(key)
        if entry is None:
            if len(_MEMO) >= _MEMO_SIZE:
                _MEMO.pop(next(iter(_MEMO)))
            entry = _MEMO[key] = (p, o, {})  # holds the memory: the addresses stay this hair's
        if name in entry[2]:
            return entry[2][name]
    out = make()
    with _MEMO_LOCK:
        return entry[2].setdefault(name, out)


def lod_steps(strands: Strands) -> tuple[int, int]:
    """(every how many strands, every how many of their vertices) a level-of-detail frame draws:
    about LOD_STRANDS strands and LOD_POINTS vertices in all."""
    step = max(1, -(-len(strands) // LOD_STRANDS))
    return step, max(1, -(-strands.n_points // (step * LOD_POINTS)))


def prepare_upload(strands: Strands) -> None:
    """Compute what uploading ``strands`` needs before a renderer does (pure numpy, any thread: the
    worker does it for a build's hair, so the frame that shows it only uploads): the points and
    tangents rows and the level of detail's strip index."""
    _memo(strands, "rows", lambda: _vertex_rows(strands, padded=True))
    _unshaded(strands)
    step, vstep = lod_steps(strands)
    if step > 1 or vstep > 1:
        _memo(strands, f"lod {step} {vstep}", lambda: strip_indices(strands.offsets, step, vstep))


def _unshaded(strands: Strands) -> np.ndarray:
    """:func:`_shade_rows` without occlusion, once per hair and colours: the memo holds the colour
    array it was made from (a recoloured hair shares its points, not its colours)."""
    colors, rows = _memo(strands, "unshaded", lambda: (strands.colors, _shade_rows(strands, None)))
    return rows if colors is strands.colors else _shade_rows(strands, None)


def _shade_rows(strands: Strands, occlusion: np.ndarray | None) -> np.ndarray:
    """(R, TEX_WIDTH, 4) float32 per vertex: occlusion (1 where None) and linear rgb colour."""
    shade = np.empty((strands.n_points, 4), np.float32)
    shade[:, 0] = 1.0 if occlusion is None else np.clip(occlusion, 0.0, 1.0)
    shade[:, 1:] = strands.vertex_colors
    return _texture_rows(shade)


def strand_textures(
    strands: Strands, occlusion: np.ndarray | None = None, selection: np.ndarray | None = None
) -> tuple[np.ndarray, ...]:
    """The four texture arrays of ``strands`` (layout in shaders.py).

    occlusion : (N,) float in [0, 1] per vertex, 1 = unoccluded (all ones when None)
    selection : (S,) bool strands to highlight (none when None)
    returns : points, tangents, per strand (selected flag, width) and per vertex (occlusion, linear rgb
        colour: ``strands.vertex_colors``, so per-vertex colours show), each (R, TEX_WIDTH, 4) float32;
        the points and tangents are computed once per hair and shared (:func:`_memo`): read-only
    """
    n = strands.n_points
    if occlusion is None:  # the unshaded rows, computed once per hair (on the worker for a build)
        shade = _unshaded(strands)
    else:
        occ = np.asarray(occlusion, np.float64).reshape(-1)
        if occ.shape != (n,):
            raise ValueError(f"occlusion needs one value per vertex ({n}), got {occ.shape}")
        shade = _shade_rows(strands, occ)
    points, tangents = _memo(strands, "rows", lambda: _vertex_rows(strands, padded=True))
    per_strand = np.zeros((len(strands), 4), np.float32)
    per_strand[:, 0] = _selection_flags(selection, len(strands))
    per_strand[:, 3] = strands.widths
    return points, tangents, _texture_rows(per_strand), shade


def _vertex_rows(strands: Strands, padded: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(N, 4) float32 points (xyz, arclength / length) and tangents (xyz: the unit root-to-tip central
    difference, as ``Strands.tangents``; the strand index as float); ``padded``: zero rows up to whole
    texture rows, shaped (R, TEX_WIDTH, 4) as :func:`_texture_rows` gives.

    One float32 pass over the segments (no gathers): a new hair's first frame waits for it.
    """
    p = np.asarray(strands.points, np.float32).reshape(-1, 3)
    n, offsets, counts = len(p), strands.offsets, strands.counts
    size = max(1, -(-n // TEX_WIDTH)) * TEX_WIDTH if padded else n
    points, tangents = np.empty((size, 4), np.float32), np.empty((size, 4), np.float32)
    points[n:] = tangents[n:] = 0.0
    d = np.empty((n + 1, 3), np.float32)  # d[i] = p[i] - p[i - 1]: zero at each root and past the end
    np.subtract(p[1:], p[:-1], out=d[1:n])
    d[0] = d[n] = 0.0
    d[offsets[1:-1]] = 0.0  # no segment joins two strands
    t = d[1:] + d[:-1]  # p[i + 1] - p[i - 1] inside a strand, the one neighbour at its ends
    norm = np.sqrt(np.einsum("ij,ij->i", t, t))
    np.divide(t, np.maximum(norm, 1e-30)[:, None], out=tangents[:n, :3])
    tangents[:n, 3] = strands.strand_index
    cs = np.cumsum(np.sqrt(np.einsum("ij,ij->i", d[:n], d[:n])), dtype=np.float64)  # from the first root
    start = cs[offsets[:-1]]
    length = cs[np.maximum(offsets[1:] - 1, 0)] - start
    inv = np.where(length > 0, 1.0 / np.where(length > 0, length, 1.0), 0.0)
    points[:n, :3] = p
    points[:n, 3] = (cs - np.repeat(start, counts)) * np.repeat(inv, counts)
    if padded:
        return points.reshape(-1, TEX_WIDTH, 4), tangents.reshape(-1, TEX_WIDTH, 4)
    return points, tangents


def _selection_flags(selection, n: int) -> np.ndarray:
    if selection is None:
        return np.zeros(n, np.float32)
    sel = np.asarray(selection, bool).reshape(-1)
    if sel.shape != (n,):
        raise ValueError(f"selection needs one flag per strand ({n}), got {sel.shape}")
    return sel.astype(np.float32)


def bust_occlusion(points: np.ndarray, bust, reach: float = 0.035, floor: float = 0.35) -> np.ndarray:
    """(N,) float32 fake self-shadowing of hair vertices ``points`` ((N, 3)) from their bust distance.

    Hair close to the scalp and body lies under other hair: it darkens to
    ``floor`` on the surface and reaches 1 at ``reach`` world units out
    (smoothstep). ``bust`` is a :class:`hairsketch.core.bust.Bust`.
    """
    d = np.clip(bust.sdf(np.asarray(points, np.float64)) / reach, 0.0, 1.0)
    return (floor + (1.0 - floor) * d * d * (3 - 2 * d)).astype(np.float32)


def _strips(offsets: np.ndarray, step: int = 1, vstep: int = 1):
    """Per strand drawn by :func:`strip_indices`: its first vertex, its vertex count n, the vertices
    drawn m and its strip's length 2m + 2."""
    offsets = np.asarray(offsets, np.int64)
    step, vstep = max(int(step), 1), max(int(vstep), 1)
    counts = np.diff(offsets)[::step]
    keep = counts >= 2
    first, n = offsets[:-1][::step][keep], counts[keep]
    m = 1 + -(-(n - 1) // vstep)  # vertices drawn per strand: 0, vstep, ..., and the last
    return first, n, m, 2 * m + 2


def strip_length(offsets: np.ndarray, step: int = 1, vstep: int = 1) -> int:
    """``len(strip_indices(offsets, step, vstep))``, without building them."""
    return int(_strips(offsets, step, vstep)[3].sum())


def strip_indices(offsets: np.ndarray, step: int = 1, vstep: int = 1) -> np.ndarray:
    """(K,) uint32 triangle-strip indices drawing every strand of ``offsets`` ((S + 1,) int64) as a ribbon
    (every ``step``-th strand when ``step`` > 1, and every ``vstep``-th vertex of each, its last vertex
    always: the level of detail drawn while the camera moves).

    Strand vertex ``i`` is GL vertices ``2i`` (left) and ``2i + 1`` (right). A
    strand of n >= 2 vertices gives ``2i0, 2i0, 2i0 + 1, ..., 2(i0 + n) - 1,
    2(i0 + n) - 1``: the repeated first and last indices join consecutive
    strands by degenerate triangles and keep the strip's parity (2n + 2 is even).
    Strands of fewer than 2 vertices are skipped.
    """
    vstep = max(int(vstep), 1)
    first, n, m, lens = _strips(offsets, step, vstep)
    if len(lens) == 0:
        return np.zeros(0, np.uint32)
    begin = np.concatenate([[0], np.cumsum(lens)[:-1]])
    k = np.arange(int(lens.sum())) - np.repeat(begin, lens)
    local = np.clip(k - 1, 0, np.repeat(2 * m - 1, lens))  # position along the strip, 0 .. 2m - 1
    vertex = np.minimum((local >> 1) * vstep, np.repeat(n - 1, lens))
    return (2 * (np.repeat(first, lens) + vertex) + (local & 1)).astype(np.uint32)


def cluster_mesh(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """A coarser copy of a triangle mesh by vertex clustering: the level of detail of the bust.

    vertices : (V, 3) float; faces : (F, 3) int; cell : side of the grid cells merged into one vertex
    returns : (V', 3) float32 vertices (each the mean of its cell's) and (F', 3) int64 faces, every
    face that did not collapse, with its winding, each once
    """
    v = np.asarray(vertices, np.float64).reshape(-1, 3)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    _, cell_of, count = np.unique(
        np.floor(v / float(cell)).astype(np.int64), axis=0, return_inverse=True, return_counts=True
    )
    cell_of = cell_of.reshape(-1)
    merged = np.zeros((len(count), 3))
    np.add.at(merged, cell_of, v)
    merged /= count[:, None]
    g = cell_of[f]
    g = g[(g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])]
    _, once = np.unique(np.sort(g, axis=1), axis=0, return_index=True)
    return merged.astype(np.float32), g[np.sort(once)]


class StrandRenderer:
    """Offscreen strand and bust renderer on a moderngl context.

    ctx : a moderngl context (``create_context()`` or a window's)
    size : (width, height) pixels of the framebuffers
    samples : MSAA samples (0 or 1 for none), clamped to what the driver allows
    """

    def __init__(
        self, ctx: moderngl.Context, size=(800, 600), samples: int = 4, style: StrandStyle = StrandStyle()
    ):
        self.ctx = ctx
        self.style = style
        self.samples = int(min(max(samples, 0), ctx.max_samples)) if samples > 1 else 0
        self._strand_prog = ctx.program(vertex_shader=STRAND_VS, fragment_shader=STRAND_FS)
        self._bust_prog = ctx.program(vertex_shader=BUST_VS, fragment_shader=BUST_FS)
        self._strand_vao = None
        self._rows = None
        self._rows_shared = False
        self._hair: Strands | None = None  # the hair uploaded (its full index is built on first use)
        self._lod_vao = None
        self.lod_step = 1
        """Every how many strands a level-of-detail frame draws (see :meth:`render`)."""
        self.lod_vstep = 1
        """Every how many vertices of those strands it draws (their last vertex always)."""
        self._textures: list[moderngl.Texture] = []
        self._n_segments = 0
        self._bust_vao = self._bust_lod_vao = None
        self._bust_buffers: list[moderngl.Buffer] = []
        self._fbos: list = []
        self._small = None  # the framebuffer of frames drawn at a fraction of the size (render's scale)
        self.size = (0, 0)
        self.resize(size)
        self._last = self._resolved

    # -- framebuffers -----------------------------------------------------------------
    def resize(self, size) -> None:
        """Recreate the framebuffers at ``size`` = (width, height) pixels (>= 1 each)."""
        w, h = (int(v) for v in size)
        if w < 1 or h < 1:
            raise ValueError(f"framebuffer size must be at least 1 x 1, got {w} x {h}")
        if (w, h) == self.size:
            return
        for obj in self._fbos:
            obj.release()
        self._small = None
        ctx = self.ctx
        self._color = ctx.texture((w, h), 3)
        depth = ctx.depth_renderbuffer((w, h))
        self._resolved = ctx.framebuffer(self._color, depth)  # also the target of aliased frames
        self._fbos = [self._resolved, self._color, depth]
        self._msaa = self._resolved
        if self.samples:
            rb = ctx.renderbuffer((w, h), 3, samples=self.samples)
            ms_depth = ctx.depth_renderbuffer((w, h), samples=self.samples)
            self._msaa = ctx.framebuffer(rb, ms_depth)
            self._fbos += [self._msaa, rb, ms_depth]
        self.size = (w, h)
        self._last = self._resolved

    def _small_target(self, scale: int) -> moderngl.Framebuffer:
        """The single-sample framebuffer of frames drawn at 1 / ``scale`` of the size (made on first use)."""
        w, h = self.size
        size = (max(1, -(-w // scale)), max(1, -(-h // scale)))
        if self._small is None or self._small.size != size:
            color, depth = self.ctx.texture(size, 3), self.ctx.depth_renderbuffer(size)
            self._small = self.ctx.framebuffer(color, depth)
            self._fbos += [self._small, color, depth]
        return self._small

    @property
    def framebuffer(self) -> moderngl.Framebuffer:
        """The resolved (single-sample) framebuffer holding the last frame."""
        return self._resolved

    # -- scene ------------------------------------------------------------------------
    def set_strands(
        self,
        strands: Strands | None,
        occlusion: np.ndarray | None = None,
        selection: np.ndarray | None = None,
    ) -> None:
        """Upload ``strands`` (replacing any before); None or empty draws no hair.

        occlusion : optional (N,) per-vertex darkening in [0, 1] (see :func:`bust_occlusion`)
        selection : optional (S,) bool strands drawn highlighted (``StrandStyle.highlight``)
        """
        for t in self._textures:
            t.release()
        if self._strand_vao is not None:
            self._strand_vao.release()
            self._index.release()
        if self._lod_vao is not None:
            self._lod_vao.release()
            self._lod_index.release()
        self._textures, self._n_segments, self._strand_vao, self._lod_vao = [], 0, None, None
        self._rows = self._hair = None
        if strands is None or strands.n_points < 2:
            return
        n_index = strip_length(strands.offsets)  # the full index itself is built on first use
        if n_index == 0:
            return
        data = strand_textures(strands, occlusion, selection)
        names = ("u_points", "u_tangents", "u_strands", "u_shade")
        for unit, (name, a) in enumerate(zip(names, data, strict=True)):
            tex = self.ctx.texture((a.shape[1], a.shape[0]), 4, memoryview(a), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._strand_prog[name].value = unit
            self._textures.append(tex)
        self._rows = (data[0].reshape(-1, 4), data[1].reshape(-1, 4), strands.offsets)
        self._rows_shared = True  # the hair's shared arrays (strand_textures): copied before a preview writes
        self._hair = strands
        self._widths = np.asarray(strands.widths, np.float32)
        self._n_segments = n_index - 2
        self.lod_step, self.lod_vstep = lod_steps(strands)
        if self.lod_step > 1 or self.lod_vstep > 1:
            key = f"lod {self.lod_step} {self.lod_vstep}"
            lod = _memo(strands, key, lambda: strip_indices(strands.offsets, self.lod_step, self.lod_vstep))
            self._lod_index = self.ctx.buffer(memoryview(lod))
            self._lod_vao = self.ctx.vertex_array(
                self._strand_prog, [], self._lod_index, index_element_size=4
            )

    def _full_vao(self):
        """The vertex array drawing every strand, its index built on the first full frame (a new
        hair's first frame is a level of detail on a slow renderer, and the backdrop draws only that)."""
        hair = self._hair
        if self._strand_vao is None and hair is not None:
            index = _memo(hair, "index", lambda: strip_indices(hair.offsets))
            self._index = self.ctx.buffer(memoryview(index))
            self._strand_vao = self.ctx.vertex_array(self._strand_prog, [], self._index, index_element_size=4)
        return self._strand_vao

    def set_selection(self, selection: np.ndarray | None) -> None:
        """Highlight the (S,) bool ``selection`` of the strands shown (None: none); one small upload."""
        if self._rows is None:
            return
        flags = np.zeros((len(self._rows[2]) - 1, 4), np.float32)
        flags[:, 0] = _selection_flags(selection, len(flags))
        flags[:, 3] = self._widths
        self._textures[2].write(_texture_rows(flags).tobytes())

    def update_points(self, strands: Strands, changed: np.ndarray | None = None) -> None:
        """Move the vertices shown to those of ``strands`` (same offsets): a deform preview.

        changed : (S,) bool strands that moved (all when None); only their
        vertices are recomputed and only the texture rows holding them are
        uploaded. Occlusion, colours and selection stay as uploaded.
        """
        if self._rows is None:
            self.set_strands(strands)
            return
        points, tangents, offsets = self._rows
        if not np.array_equal(offsets, strands.offsets):
            raise ValueError("update_points needs the same strands (offsets) as were uploaded")
        if self._rows_shared:  # the uploaded hair's arrays are shared (strand_textures): a copy of our own
            points, tangents = points.copy(), tangents.copy()
            self._rows, self._rows_shared = (points, tangents, offsets), False
        idx = np.arange(len(strands)) if changed is None else np.flatnonzero(changed)
        if len(idx) == 0:
            return
        sub = strands.subset(idx)
        p, t = _vertex_rows(sub)
        t[:, 3] = idx[sub.strand_index]
        counts = strands.counts[idx]
        within = np.arange(sub.n_points) - np.repeat(sub.offsets[:-1], counts)
        rows = np.repeat(offsets[:-1][idx], counts) + within
        points[rows], tangents[rows] = p, t
        r0, r1 = int(rows.min()) // TEX_WIDTH, int(rows.max()) // TEX_WIDTH + 1
        for tex, a in zip(self._textures[:2], (points, tangents), strict=True):
            band = a[r0 * TEX_WIDTH : r1 * TEX_WIDTH]  # whole rows (padded as the textures), contiguous
            tex.write(memoryview(band), viewport=(0, r0, TEX_WIDTH, r1 - r0))

    def set_bust(self, vertices: np.ndarray | None, faces: np.ndarray | None = None, normals=None) -> None:
        """Upload a triangle mesh: vertices (V, 3), faces (F, 3) int, optional normals (V, 3); None clears."""
        for b in self._bust_buffers:
            b.release()
        self._bust_buffers, self._bust_vao, self._bust_lod_vao = [], None, None
        if vertices is None:
            return
        v = np.asarray(vertices, np.float32).reshape(-1, 3)
        f = np.asarray(faces, np.int64).reshape(-1, 3)
        if len(f) and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"bust faces index vertices 0..{len(v) - 1}, got {f.min()}..{f.max()}")
        n = _vertex_normals(v, f) if normals is None else np.asarray(normals, np.float32).reshape(-1, 3)
        self._bust_vao = self._mesh_vao(v, f, n)
        self._bust_lod_vao = self._bust_vao
        if len(f) > 4 * 2500:  # a detailed mesh: orbit frames draw a coarse copy (cluster_mesh)
            lv, lf = cluster_mesh(v, f, LOD_BUST_CELL)
            if len(lf):
                self._bust_lod_vao = self._mesh_vao(lv, lf, _vertex_normals(lv, lf))

    def _mesh_vao(self, v: np.ndarray, f: np.ndarray, n: np.ndarray):
        vbo = self.ctx.buffer(np.column_stack([v, n]).astype(np.float32).tobytes())
        ibo = self.ctx.buffer(f.astype(np.uint32).tobytes())
        vao = self.ctx.vertex_array(self._bust_prog, [(vbo, "3f 3f", "in_pos", "in_normal")], ibo)
        self._bust_buffers += [vbo, ibo, vao]
        return vao

    # -- drawing ----------------------------------------------------------------------
    def render(self, camera: OrbitCamera, antialias: bool = True, lod: bool = False, scale: int = 1) -> None:
        """Draw the scene seen by ``camera`` into :attr:`framebuffer` (MSAA resolved).

        antialias=False skips MSAA for this frame (a fast frame while the user
        drags, where MSAA is expensive, as on a software renderer); lod=True
        draws every :attr:`lod_step`-th strand (at most about LOD_STRANDS),
        every :attr:`lod_vstep`-th vertex of each (about LOD_POINTS in all),
        twice as wide on screen at least, then LOD_WIDEN times, for frames while
        the camera moves. ``scale`` > 1 draws
        at 1 / scale of the size, without MSAA, into a framebuffer of its own
        that :meth:`read` then reads (the camera-moving frames of a software
        renderer, shown stretched); with lod, such a frame also draws the
        bust's coarse copy (:func:`cluster_mesh`, ``LOD_BUST_CELL``).
        """
        ctx, st = self.ctx, self.style
        scale = max(int(scale), 1)
        target = self._small_target(scale) if scale > 1 else self._msaa if antialias else self._resolved
        w, h = target.size if scale > 1 else self.size
        view = gl_bytes(camera.view_matrix())
        proj = gl_bytes(camera.projection_matrix(w / h))
        ortho = 1.0 if camera.fov == 0 else 0.0
        light, fill = tuple(_unit(st.light)), tuple(_unit(st.fill))
        target.use()
        ctx.viewport = (0, 0, w, h)
        target.clear(*(float(c) for c in st.background), 1.0, depth=1.0)  # sRGB, unshaded
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        if self._bust_vao is not None:
            p = self._bust_prog
            p["u_view"].write(view)
            p["u_proj"].write(proj)
            p["u_light"].value, p["u_fill"].value = light, fill
            p["u_color"].value = tuple(st.bust_color)
            p["u_ortho"].value = ortho
            (self._bust_lod_vao if lod and scale > 1 else self._bust_vao).render(moderngl.TRIANGLES)
        if self._n_segments:
            p = self._strand_prog
            p["u_view"].write(view)
            p["u_proj"].write(proj)
            p["u_viewport"].value = (float(w), float(h))
            wide = 2.0 / scale if lod else 1.0  # twice as wide on the full-size screen
            lod = lod and self._lod_vao is not None
            p["u_min_px"].value = float(st.min_px_width) * max(wide, 1.0)
            # fewer strands drawn wider, so the hair keeps more of its fill
            p["u_widen"].value = LOD_WIDEN if lod else 1.0
            p["u_taper"].value = float(st.taper)
            p["u_jitter"].value = float(st.jitter)
            p["u_root_dark"].value = float(st.root_darkness)
            p["u_light"].value, p["u_fill"].value = light, fill
            p["u_ambient"].value = float(st.ambient)
            p["u_spec"].value = tuple(float(x) for x in st.specular)
            p["u_shift"].value = tuple(float(x) for x in st.shift)
            p["u_highlight"].value = tuple(float(x) for x in st.highlight)
            for unit, tex in enumerate(self._textures):
                tex.use(unit)
            (self._lod_vao if lod else self._full_vao()).render(moderngl.TRIANGLE_STRIP)
        if target is self._msaa and target is not self._resolved:
            ctx.copy_framebuffer(self._resolved, target)
        self._last = self._resolved if target is self._msaa else target

    def read(self) -> np.ndarray:
        """(H, W, 3) uint8 sRGB pixels of the last frame, top row first (its own size when it was drawn
        at a ``scale``)."""
        w, h = self._last.size
        data = self._last.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()

    def blit(self, target: moderngl.Framebuffer | None = None) -> None:
        """Copy the last frame into ``target`` (the context's screen when None), same size."""
        self.ctx.copy_framebuffer(self.ctx.screen if target is None else target, self._resolved)

    def release(self) -> None:
        """Free every GL object this renderer made (the context stays)."""
        self.set_strands(None)
        self.set_bust(None)
        for obj in self._fbos + [self._strand_prog, self._bust_prog]:
            obj.release()
        self._fbos = []


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(V, 3) float32 area-weighted vertex normals of the mesh (v (V, 3), f (F, 3))."""
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(norm > 0, norm, 1.0)).astype(np.float32)
