"""USC-HairSalon ``.data`` strands.

Layout, all little-endian: int32 strand count ``S``; then per strand an int32
vertex count ``n`` followed by ``n x 3`` float32 coordinates. Nothing else:
colors and widths are not stored (reading gives the defaults of
:class:`~hairsketch.core.strands.Strands`).

Reading is strict: a negative count, a count that needs more bytes than
remain, a non-finite coordinate, or bytes after the last strand raise
:class:`StrandFileError`. Every count is checked against the bytes remaining
before anything is allocated from it.

The real dataset holds placeholder strands at bald scalp points, with 0 or 1
vertices. A :class:`Strands` cannot hold a strand without vertices, so
strands with fewer than ``min_vertices`` (default 1) vertices are dropped;
``min_vertices=2`` drops the 1-vertex placeholders too. ``return_index=True``
also returns each kept strand's position in the file (its scalp point).
"""

from __future__ import annotations

import struct

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.strands.formats.common import (
    StrandFileError,
    check_counts,
    check_writable,
    file_name,
    first_non_finite,
    locate,
    read_file,
    write_file,
)

__all__ = ["decode_data", "encode_data", "read_data", "write_data"]

_INT32_MAX = 2**31 - 1
_COUNT = struct.Struct("<i")


def read_data(path, *, min_vertices: int = 1, return_index: bool = False):
    """Strands of a USC-HairSalon ``.data`` file.

    Returns ``Strands``, or ``(Strands, index)`` with ``index : (S,) int64``
    the file position of each kept strand when ``return_index`` is true.
    """
    buf = read_file(path, fixed=4, per_strand=4, per_point=12)
    return decode_data(buf, path, min_vertices=min_vertices, return_index=return_index)


def write_data(path, strands: Strands) -> None:
    """Write positions only (the format has no colors or widths)."""
    write_file(path, encode_data(strands, path))


def decode_data(buf: bytes, name=None, *, min_vertices: int = 1, return_index: bool = False):
    """Parse ``.data`` bytes; ``name`` labels error messages. See :func:`read_data`."""
    if not isinstance(min_vertices, (int, np.integer)) or min_vertices < 1:
        raise ValueError(f"min_vertices must be an integer >= 1, got {min_vertices!r}")
    name = file_name(name)
    counts, points = _parse(memoryview(buf).cast("B"), name)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    v = first_non_finite(points)
    if v >= 0:
        k, j = locate(offsets, v)
        raise StrandFileError(name, f"strand {k} vertex {j} has a non-finite coordinate {points[v].tolist()}")
    index = np.arange(len(counts), dtype=np.int64)
    keep = counts >= min_vertices
    if not keep.all():
        if counts[~keep].any():  # strands of 0 vertices own no points
            points = points[np.repeat(keep, counts)]
        counts, index = counts[keep], index[keep]
        offsets = np.concatenate([[0], np.cumsum(counts)])
    strands = Strands(points, offsets)
    return (strands, index) if return_index else strands


def encode_data(strands: Strands, name=None) -> bytes:
    """The ``.data`` bytes of ``strands`` (positions only)."""
    check_writable(name, strands, colors=False, widths=False)
    s, n = len(strands), strands.n_points
    if s > _INT32_MAX or (s and int(strands.counts.max()) > _INT32_MAX):
        raise StrandFileError(name, "cannot write: .data counts are int32, and a count exceeds 2^31 - 1")
    out = np.empty(1 + s + 3 * n, dtype="<f4")
    as_int = out.view("<i4")
    as_int[0] = s
    count_at = 1 + np.arange(s) + 3 * strands.offsets[:-1]
    as_int[count_at] = strands.counts
    is_coord = np.ones(out.size, dtype=bool)
    is_coord[0] = False
    is_coord[count_at] = False
    out[is_coord] = strands.points.reshape(-1)
    return out.tobytes()


def _parse(buf: memoryview, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertex counts (S,) int64 and points (N, 3) float32 of a whole file."""
    size = len(buf)
    if size < 4:
        raise StrandFileError(name, f"truncated: {size} bytes, too short for the int32 strand count")
    s = _COUNT.unpack_from(buf, 0)[0]
    if s < 0:
        raise StrandFileError(name, f"negative strand count ({s})")
    if 4 * s > size - 4:
        raise StrandFileError(
            name,
            f"claims {s} strands but the {size - 4} bytes after the count hold at most {(size - 4) // 4}",
        )
    check_counts(name, s, 0)
    if s == 0:
        if size > 4:
            raise StrandFileError(name, f"{size - 4} trailing bytes after a strand count of 0")
        return np.zeros(0, np.int64), np.zeros((0, 3), np.float32)
    # Common case, vectorized: every strand has the first strand's vertex count.
    n0 = _COUNT.unpack_from(buf, 4)[0]
    check_counts(name, s, (size - 4 - 4 * s) // 12)  # the most points the bytes can hold
    if n0 >= 0 and size == 4 + s * (4 + 12 * n0):
        words = np.frombuffer(buf, dtype="<i4", offset=4).reshape(s, 1 + 3 * n0)
        if (words[:, 0] == n0).all():
            points = words[:, 1:].view("<f4").reshape(-1, 3).astype(np.float32)
            return np.full(s, n0, dtype=np.int64), points
    counts = _walk_counts(buf, s, name)
    floats = np.frombuffer(buf, dtype="<f4", offset=4)
    is_coord = np.ones(floats.size, dtype=bool)
    is_coord[np.concatenate([[0], np.cumsum(1 + 3 * counts)[:-1]])] = False
    return counts, floats[is_coord].reshape(-1, 3).astype(np.float32, copy=False)


def _walk_counts(buf: memoryview, s: int, name: str) -> np.ndarray:
    """Follow the count chain (S,) int64, checking each count against the bytes left."""
    size = len(buf)
    counts = np.empty(s, dtype=np.int64)  # s <= (size - 4) / 4, checked by the caller
    unpack = _COUNT.unpack_from
    pos = 4
    for k in range(s):
        left = size - pos
        if left < 4:
            raise StrandFileError(
                name, f"truncated: the file ends before strand {k}'s vertex count ({s} strands claimed)"
            )
        n = unpack(buf, pos)[0]
        pos += 4
        if n < 0:
            raise StrandFileError(name, f"strand {k} has a negative vertex count ({n})")
        if 12 * n > left - 4:
            raise StrandFileError(
                name, f"strand {k} claims {n} vertices but only {left - 4} bytes remain (truncated?)"
            )
        counts[k] = n
        pos += 12 * n
    if pos != size:
        raise StrandFileError(
            name, f"{size - pos} trailing bytes after the last of {s} strands (is the strand count wrong?)"
        )
    return counts
