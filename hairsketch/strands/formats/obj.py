"""Wavefront OBJ polylines: ``v x y z [r g b]`` vertices and one ``l`` line per strand.

Reading:

- ``v`` lines have 3 numbers (x y z) or 6 (x y z r g b, colors in [0, 1],
  **sRGB-encoded** as Blender and most OBJ readers take them, turned into
  linear RGB on reading). When every ``v`` line has a color, each vertex's
  color is read: a strand whose vertices share one color reads as that
  strand color, otherwise the strands get per-vertex colors. When some have
  none, a strand's color is the color of its first vertex, or the default
  color when that vertex has none. Widths are not stored: reading gives the
  default width.
- ``l`` indices count from 1; negative indices count back from the last
  vertex defined before the line (-1 is that vertex). ``i/j`` index pairs
  keep the vertex index. Lines may reuse vertices; vertices that no ``l``
  line uses are ignored.
- A strand of one vertex is written ``l i i``; so reading turns an ``l``
  line of exactly two equal indices, and an ``l`` line of one index, into a
  single-vertex strand.
- ``vn``, ``vt``, ``#`` comments (also at the end of a line), ``o``, ``g``
  and every other keyword are ignored;
  an ``f`` line raises ("this OBJ holds a mesh, not strands"), as do vertices
  without any ``l`` line, a bad number, a non-finite number, an index out of
  range and binary (NUL) bytes. Lines may end in ``\\n``, ``\\r\\n`` or
  ``\\r``; a trailing backslash continues a line.

Writing puts every coordinate (and color) as ``%.9g``, which reads back to
the same float32 bit for bit; each vertex carries its color (its strand's, or
its own when ``Strands.colors`` is per vertex) unless ``colors=False``,
sRGB-encoded (linear colors clipped to [0, 1] first; they read back within
1e-6).
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from hairsketch.core.strands import DEFAULT_COLOR, Strands
from hairsketch.strands.formats.common import (
    StrandFileError,
    check_counts,
    check_writable,
    colors_from_vertices,
    file_name,
    linear_to_srgb,
    read_file,
    srgb_to_linear,
    write_file,
)

__all__ = ["decode_obj", "encode_obj", "read_obj", "write_obj"]

_V, _L, _F, _SPACE, _NL = ord("v"), ord("l"), ord("f"), ord(" "), ord("\n")
_CHUNK = 1 << 14  # strands formatted per string template


def read_obj(path) -> Strands:
    """Strands of an OBJ file of polylines."""
    return decode_obj(read_file(path, text=True), path)


def write_obj(path, strands: Strands, *, colors: bool = True) -> None:
    """Write ``v`` lines (with the strand color when ``colors``) and one ``l`` line per strand."""
    write_file(path, encode_obj(strands, path, colors=colors))


def encode_obj(strands: Strands, name=None, *, colors: bool = True) -> bytes:
    """The OBJ text of ``strands`` as ASCII bytes."""
    check_writable(name, strands, colors=colors, widths=False)
    s, n = len(strands), strands.n_points
    parts = [
        f"# hairsketch strands: {s} strands, {n} vertices\n",
        f"# v x y z{' r g b (the vertex color)' if colors else ''}; a single-vertex strand is 'l i i'\n",
    ]
    counts = strands.counts.tolist()
    offsets = strands.offsets.tolist()
    points = strands.points.astype(np.float64)
    per_vertex = colors and strands.per_vertex_colors
    # OBJ readers (Blender) take sRGB
    strand_rgb = np.zeros((0, 3)) if per_vertex else linear_to_srgb(strands.colors).astype(np.float64)
    rgb = [f" {r:.9g} {g:.9g} {b:.9g}\n" for r, g, b in strand_rgb.tolist()]
    for a in range(0, 0 if per_vertex else s, _CHUNK):
        b = min(a + _CHUNK, s)
        if colors:
            template = "".join([("v %.9g %.9g %.9g" + rgb[i]) * counts[i] for i in range(a, b)])
        else:
            template = "v %.9g %.9g %.9g\n" * (offsets[b] - offsets[a])
        parts.append(template % tuple(points[offsets[a] : offsets[b]].ravel().tolist()))
    if per_vertex:  # x y z r g b of every vertex
        xyzrgb = np.concatenate([points, linear_to_srgb(strands.colors).astype(np.float64)], axis=1)
        parts.append(("v %.9g %.9g %.9g %.9g %.9g %.9g\n" * n) % tuple(xyzrgb.ravel().tolist()))
    if s:
        parts.append(_l_lines(strands.counts))
    return "".join(parts).encode("ascii")


def _l_lines(counts: np.ndarray) -> str:
    """``l`` lines for consecutive vertices, ``counts`` (S,) per strand; ``l i i`` for one vertex."""
    per_line = np.maximum(counts, 2)
    ids = np.repeat(np.arange(1, counts.sum() + 1), np.repeat(np.where(counts == 1, 2, 1), counts))
    body = " ".join(map(str, ids.tolist()))
    digits = np.searchsorted(10 ** np.arange(1, 19, dtype=np.int64), ids, side="right") + 1
    token_end = np.cumsum(digits + 1) - 1  # the space (or the end) after each index
    cut = np.concatenate([[-1], token_end[np.cumsum(per_line) - 1]])
    return "".join(
        [f"l {body[a + 1 : b]}\n" for a, b in zip(cut[:-1].tolist(), cut[1:].tolist(), strict=True)]
    )


def decode_obj(data: bytes, name=None) -> Strands:
    """Parse OBJ bytes; ``name`` labels error messages. See the module notes."""
    name = file_name(name)
    text = _normalize(bytes(data), name)
    lines = _Lines(text)
    if text.count(b"#") > np.count_nonzero(lines.first == ord("#")):  # a comment after data
        text = re.sub(rb"#[^\n]*", b"", text)
        lines = _Lines(text)
    if lines.leading_space.any():
        text = re.sub(rb"(?m)^ +", b"", text)
        lines = _Lines(text)
    kind = lines.keyword()
    if (kind == _F).any():
        no = int(np.argmax(kind == _F)) + 1
        raise StrandFileError(name, f"line {no}: this OBJ holds a mesh (an 'f' face line), not strands")
    is_v, is_l = kind == _V, kind == _L
    nv, nl = int(is_v.sum()), int(is_l.sum())
    if nl == 0:
        if nv:
            raise StrandFileError(name, f"holds {nv} vertices but no 'l' lines: points, not strands")
        return Strands.empty()
    check_counts(name, nl, nv)
    v_line = np.flatnonzero(is_v)
    l_line = np.flatnonzero(is_l)
    idx, per_line = _indices(text, lines, l_line, name)
    # resolve 1-based and negative relative indices to 0-based vertex rows
    tok_line = np.repeat(np.arange(nl), per_line)
    defined = np.cumsum(is_v)[l_line][tok_line]  # vertices defined before each token's line
    rows = np.where(idx < 0, defined + idx, idx - 1)
    bad = (idx == 0) | (rows < 0) | (rows >= nv)
    if bad.any():
        t = int(np.argmax(bad))
        no = int(l_line[tok_line[t]]) + 1
        why = "is not an OBJ index (they count from 1)" if idx[t] == 0 else "is out of range"
        raise StrandFileError(name, f"line {no}: vertex index {idx[t]} {why}; the file has {nv} vertices")
    first = np.concatenate([[0], np.cumsum(per_line)[:-1]])
    pair = per_line == 2
    single = np.zeros(nl, dtype=bool)
    single[pair] = rows[first[pair]] == rows[first[pair] + 1]
    if single.any():  # 'l i i' is a single-vertex strand
        keep = np.ones(rows.size, dtype=bool)
        keep[first[single] + 1] = False
        rows, per_line = rows[keep], per_line - single
        first = np.concatenate([[0], np.cumsum(per_line)[:-1]])
    used, used_of_row = np.unique(rows, return_inverse=True)
    verts, used_colors, all_colored = _vertices(text, lines, v_line, used, name)
    offsets = np.concatenate([[0], np.cumsum(per_line)])
    colors = used_colors[used_of_row]
    colors = colors_from_vertices(colors, offsets) if all_colored else colors[offsets[:-1]]
    return Strands(verts[rows], offsets, colors)


# -- text scanning ------------------------------------------------------------
def _normalize(text: bytes, name: str) -> bytes:
    """One ``\\n`` per line, spaces for tabs, continuations joined, a final newline."""
    if b"\0" in text:
        raise StrandFileError(name, "holds binary data (NUL bytes), not OBJ text")
    if b"\r" in text:
        text = text.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    if b"\\" in text:
        text = re.sub(rb"\\[ \t]*\n", b" ", text)
    if b"\t" in text:
        text = text.replace(b"\t", b" ")
    if not text.endswith(b"\n"):
        text += b"\n"
    return text


class _Lines:
    """Line starts and lengths (L,) of newline-terminated text."""

    def __init__(self, text: bytes):
        self.a = np.frombuffer(text, dtype=np.uint8)
        ends = np.flatnonzero(self.a == _NL)
        self.starts = np.concatenate([[0], ends[:-1] + 1]).astype(np.int64)
        self.lengths = ends - self.starts
        self.first = self.a[self.starts]
        self.second = self.a[np.minimum(self.starts + 1, self.a.size - 1)]
        self.leading_space = self.first == _SPACE

    def keyword(self) -> np.ndarray:
        """(L,) the keyword byte of single-letter keyword lines (v, l, f, ...), else 0."""
        one_letter = (self.lengths > 0) & ((self.second == _SPACE) | (self.lengths == 1))
        return np.where(one_letter, self.first, 0)

    def select(self, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bytes (read-only) of lines ``which`` (K,), and their starts (K,) in them."""
        first, last = int(which[0]), int(which[-1])
        if last - first + 1 == which.size:  # one block of lines: a view, no copy
            lo, hi = self.starts[first], self.starts[last] + self.lengths[last] + 1
            return self.a[lo:hi], self.starts[which] - lo
        take = np.zeros(self.starts.size, dtype=bool)
        take[which] = True
        sub = self.a[np.repeat(take, self.lengths + 1)]
        lens = self.lengths[which] + 1
        return sub, np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)


def _token_starts(sub: np.ndarray) -> np.ndarray:
    """(T,) positions where a whitespace-separated token begins."""
    ws = sub <= _SPACE
    start = ~ws
    start[1:] &= ws[:-1]
    return np.flatnonzero(start)


def _numbers(sub: np.ndarray, dtype) -> np.ndarray | None:
    """All whitespace-separated numbers in the bytes ``sub``; None if any token is not one."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)
            return np.fromstring(sub.tobytes(), dtype=dtype, sep=" ")
    except (ValueError, DeprecationWarning):
        return None


def _vertices(text, lines, v_line, roots, name):
    """Positions (V, 3) float32 of the ``v`` lines ``v_line``, colors (R, 3) of vertices ``roots``,
    and whether every ``v`` line has a color.

    Only the colors of ``roots`` (sorted unique vertex rows) are read; vertices
    without a color give the default color.
    """
    nv = v_line.size
    sub, starts = lines.select(v_line)
    tok = _token_starts(sub)
    width = tok.size // nv
    if width in (4, 7) and tok.size == width * nv and np.array_equal(tok[::width], starts):
        ends = np.append(starts[1:], sub.size)  # just past each line's newline
        xyz_end = tok[4::7] if width == 7 else ends
        xyz = _numbers(_ranges(sub, tok[1::width], xyz_end), np.float64)
        if xyz is not None and xyz.size == 3 * nv:
            colors = np.broadcast_to(np.asarray(DEFAULT_COLOR, np.float64), (roots.size, 3))
            if width == 7:
                colors = _numbers(_ranges(sub, xyz_end[roots], ends[roots]), np.float64)
                colors = None if colors is None else srgb_to_linear(colors)
            if colors is not None and colors.size == 3 * roots.size:
                return (*_checked(xyz.reshape(nv, 3), colors.reshape(-1, 3), v_line, roots, name), width == 7)
    # slow path: mixed widths or a bad line; line by line, naming the line
    all_lines = text.split(b"\n")
    values = np.zeros((nv, 6))
    values[:, 3:] = np.nan
    all_colored = True
    for i, li in enumerate(v_line.tolist()):
        line = all_lines[li]
        nums = _numbers(np.frombuffer(line[1:] + b"\n", dtype=np.uint8), np.float64)
        if nums is None:
            raise StrandFileError(name, f"line {li + 1}: cannot read the numbers of {_show(line)}")
        if nums.size not in (3, 6):
            raise StrandFileError(
                name,
                f"line {li + 1}: a vertex needs 3 numbers (x y z) or 6 (x y z r g b), found {nums.size}",
            )
        values[i, : nums.size] = nums
        if nums.size == 6 and not np.isfinite(nums[3:]).all():
            values[i, 3:] = np.inf  # refused by _checked, not mistaken for "no color"
        all_colored &= nums.size == 6
    colors = values[roots, 3:]
    plain = np.isnan(colors).all(axis=1)
    colors[~plain] = srgb_to_linear(colors[~plain])
    colors[plain] = DEFAULT_COLOR
    return (*_checked(values[:, :3], colors, v_line, roots, name), all_colored)


def _checked(xyz, colors, v_line, roots, name):
    """float32 positions and colors, refusing NaN, inf and numbers beyond float32."""
    with np.errstate(over="ignore"):
        xyz, colors = xyz.astype(np.float32), colors.astype(np.float32)
    for values, rows, what in ((xyz, None, "coordinate"), (colors, roots, "color")):
        bad = ~np.isfinite(values).all(axis=1)
        if bad.any():
            row = int(np.argmax(bad)) if rows is None else int(rows[np.argmax(bad)])
            raise StrandFileError(
                name, f"line {int(v_line[row]) + 1}: non-finite vertex {what} (or beyond float32 range)"
            )
    return xyz, colors


def _ranges(sub: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The bytes of ``sub`` in the sorted, disjoint ranges ``[lo, hi)`` (K,); each ends in whitespace."""
    bounds = np.stack([lo, hi], axis=1).ravel()
    lengths = np.diff(np.concatenate([[0], bounds, [sub.size]]))
    inside = np.zeros(lengths.size, dtype=bool)
    inside[1::2] = True
    return sub[np.repeat(inside, lengths)]


def _indices(text, lines, l_line, name):
    """Indices as written (T,) int64 and their count per ``l`` line (K,)."""
    nl = l_line.size
    sub, starts = lines.select(l_line)
    if (sub == ord("/")).any():  # 'i/j' pairs: keep the vertex index
        sub = np.frombuffer(re.sub(rb"/[^ \n]*", b"", sub.tobytes()), dtype=np.uint8)
        starts = np.concatenate([[0], np.flatnonzero(sub == _NL)[:-1] + 1])
    tok = _token_starts(sub)
    per_line = np.bincount(np.searchsorted(starts, tok, side="right") - 1, minlength=nl) - 1
    if (per_line < 1).any():
        li = int(l_line[np.argmax(per_line < 1)])
        raise StrandFileError(name, f"line {li + 1}: an 'l' line needs at least one vertex index")
    sub = sub.copy()
    sub[starts] = _SPACE  # the 'l' keywords
    idx = _numbers(sub, np.int64)
    if idx is not None and idx.size == per_line.sum():
        return idx, per_line
    all_lines = text.split(b"\n")
    for li in l_line.tolist():
        line = re.sub(rb"/[^ \n]*", b"", all_lines[li])
        if _numbers(np.frombuffer(line[1:] + b"\n", dtype=np.uint8), np.int64) is None:
            raise StrandFileError(name, f"line {li + 1}: bad vertex index in {_show(line)}")
    raise StrandFileError(name, "cannot read the 'l' lines")  # unreachable in practice


def _show(line: bytes, limit: int = 60) -> str:
    s = line.decode("latin-1")
    return repr(s if len(s) <= limit else s[:limit] + "...")
