"""cyHair ``.hair`` strands (Cem Yuksel's hair model format).

Layout, all little-endian: a 128-byte header

    char[4] "HAIR" (lowercase "hair" is read too), uint32 strand count S,
    uint32 point count P, uint32 array flags (segments 1, points 2,
    thickness 4, transparency 8, colors 16), uint32 default segments,
    float32 default thickness, float32 default transparency,
    float32[3] default color, char[88] info;

then the arrays that the flags name, in flag order: uint16 segments per strand
(a strand has segments + 1 points), P x 3 float32 points, P float32
thickness, P float32 transparency, P x 3 float32 colors. A missing segments,
thickness or color array means every strand uses the header's default; a
default thickness outside ``PLAUSIBLE_WIDTH`` (real files hold 1.0, a 0.82 m
strand) is not used: the strands get ``DEFAULT_WIDTH`` and an
:class:`~hairsketch.limits.InputWarning` says so.

Reading: a strand's width is the thickness of its first point; colors read
per strand when every strand's points share one, else per point (per-vertex
``Strands.colors``); transparency is ignored. The points array is
required. The file size must be exactly what the header describes: missing
bytes are "truncated", extra bytes are "trailing bytes", both errors.
Unknown flag bits, a bad signature and non-finite points, thickness or
colors are errors too.

Writing stores segments, points, thickness (the strand width at every point)
and colors (the color of every point: ``Strands.vertex_colors``); no transparency. A strand may
have at most 65536 points (uint16 segments).
"""

from __future__ import annotations

import struct

import numpy as np

from hairsketch.core.strands import DEFAULT_COLOR, DEFAULT_WIDTH, Strands
from hairsketch.strands.formats.common import (
    StrandFileError,
    check_counts,
    check_writable,
    colors_from_vertices,
    file_name,
    first_non_finite,
    locate,
    read_file,
    write_file,
)

__all__ = ["decode_hair", "encode_hair", "read_hair", "write_hair", "HEADER_SIZE"]

HEADER_SIZE = 128
_HEADER = struct.Struct("<4s4I5f88s")
SEGMENTS, POINTS, THICKNESS, TRANSPARENCY, COLORS = 1, 2, 4, 8, 16
_ALL_FLAGS = SEGMENTS | POINTS | THICKNESS | TRANSPARENCY | COLORS
_INFO = b"hairsketch strands"
_UINT32_MAX = 2**32 - 1
#: Widths a header's default thickness may give, world units (0.8 um to 8 mm); others fall back.
PLAUSIBLE_WIDTH = (1e-6, 1e-2)


def read_hair(path) -> Strands:
    """Strands of a cyHair ``.hair`` file, with widths and colors (signature checked first)."""
    from hairsketch.strands.formats.alembic import check_readable

    check_readable(path, "cyHair", (b"HAIR", b"hair"))
    return decode_hair(read_file(path, fixed=HEADER_SIZE, per_strand=2, per_point=32), path)


def write_hair(path, strands: Strands) -> None:
    """Write points, per-point thickness (strand widths) and per-point colors."""
    write_file(path, encode_hair(strands, path))


def decode_hair(buf: bytes, name=None) -> Strands:
    """Parse ``.hair`` bytes; ``name`` labels error messages."""
    name = file_name(name)
    buf = memoryview(buf).cast("B")
    size = len(buf)
    if size < HEADER_SIZE:
        raise StrandFileError(name, f"truncated: {size} bytes, too short for the {HEADER_SIZE}-byte header")
    sig, s, p, flags, default_segments, thick, _, r, g, b, _ = _HEADER.unpack_from(buf, 0)
    if sig not in (b"HAIR", b"hair"):
        raise StrandFileError(name, f"bad signature {bytes(sig)!r}, expected b'HAIR': not a cyHair file")
    if flags & ~_ALL_FLAGS:
        raise StrandFileError(name, f"unknown array flags 0x{flags & ~_ALL_FLAGS:x} in the header")
    if not flags & POINTS:
        raise StrandFileError(name, "the header's flags say the file has no points array")
    pos = HEADER_SIZE
    if flags & SEGMENTS:
        if 2 * s > size - pos:
            raise StrandFileError(
                name,
                f"truncated: claims {s} strands, whose segment counts need {2 * s} bytes, "
                f"but only {size - pos} bytes follow the header",
            )
        counts = np.frombuffer(buf, dtype="<u2", count=s, offset=pos).astype(np.int64) + 1
        pos += 2 * s
        total = int(counts.sum())
        what = "the segment counts add up to"
    else:
        counts = None
        total = s * (default_segments + 1)
        what = f"{s} strands of {default_segments} default segments need"
    if total != p:
        raise StrandFileError(name, f"the header claims {p} points but {what} {total} points")
    per_point = 12 + 4 * bool(flags & THICKNESS) + 4 * bool(flags & TRANSPARENCY) + 12 * bool(flags & COLORS)
    expected = pos + per_point * p
    if expected > size:
        raise StrandFileError(
            name, f"truncated: the header's counts need {expected} bytes but the file has {size}"
        )
    if expected < size:
        raise StrandFileError(name, f"{size - expected} trailing bytes after the arrays the header describes")
    check_counts(name, s, p)
    if counts is None:  # allocate only now that s * (d + 1) points are known to be in the file
        counts = np.full(s, default_segments + 1, dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    points = np.frombuffer(buf, dtype="<f4", count=3 * p, offset=pos).reshape(-1, 3).astype(np.float32)
    pos += 12 * p
    _check_finite(name, points, offsets, "coordinate")
    first = offsets[:-1]
    widths = np.float32(thick)
    plausible = PLAUSIBLE_WIDTH[0] <= widths <= PLAUSIBLE_WIDTH[1]
    if not flags & THICKNESS and np.isfinite(widths) and not plausible:
        import warnings

        from hairsketch.limits import InputWarning

        warnings.warn(
            InputWarning(
                f"{name}: the header's default thickness {thick:g} is not a plausible strand width "
                f"({PLAUSIBLE_WIDTH[0]:g} to {PLAUSIBLE_WIDTH[1]:g} world units, 1 unit = 0.82 m); "
                f"using the default width {DEFAULT_WIDTH:g}"
            ),
            stacklevel=2,
        )
        widths = np.float32(DEFAULT_WIDTH)
    if flags & THICKNESS:
        thickness = np.frombuffer(buf, dtype="<f4", count=p, offset=pos)
        pos += 4 * p
        _check_finite(name, thickness, offsets, "thickness")
        widths = thickness[first]
    elif not np.isfinite(widths):
        raise StrandFileError(name, f"the header's default thickness is not finite ({thick})")
    if flags & TRANSPARENCY:
        pos += 4 * p
    colors = np.array([r, g, b], dtype=np.float32)
    if flags & COLORS:
        point_colors = np.frombuffer(buf, dtype="<f4", count=3 * p, offset=pos).reshape(-1, 3)
        _check_finite(name, point_colors, offsets, "color")
        colors = colors_from_vertices(point_colors, offsets)
    elif not np.isfinite(colors).all():
        raise StrandFileError(name, f"the header's default color is not finite ({[r, g, b]})")
    return Strands(points, offsets, colors, widths)


def encode_hair(strands: Strands, name=None) -> bytes:
    """The ``.hair`` bytes of ``strands``: segments, points, thickness and colors."""
    check_writable(name, strands, colors=True, widths=True)
    s, p = len(strands), strands.n_points
    counts = strands.counts
    if s and int(counts.max()) > 65536:
        k = int(np.argmax(counts))
        raise StrandFileError(
            name, f"cannot write: strand {k} has {counts[k]} points; cyHair stores at most 65536 per strand"
        )
    if s > _UINT32_MAX or p > _UINT32_MAX:
        raise StrandFileError(name, "cannot write: cyHair counts are uint32, and a count exceeds 2^32 - 1")
    color0 = strands.vertex_colors[0] if s else DEFAULT_COLOR
    header = _HEADER.pack(
        b"HAIR",
        s,
        p,
        SEGMENTS | POINTS | THICKNESS | COLORS,
        int(counts[0]) - 1 if s else 0,
        float(strands.widths[0]) if s else DEFAULT_WIDTH,
        0.0,
        *(float(c) for c in color0),
        _INFO.ljust(88, b"\0"),
    )
    return b"".join(
        [
            header,
            (counts - 1).astype("<u2").tobytes(),
            strands.points.astype("<f4").tobytes(),
            np.repeat(strands.widths, counts).astype("<f4").tobytes(),
            strands.vertex_colors.astype("<f4").tobytes(),
        ]
    )


def _check_finite(name: str, values: np.ndarray, offsets: np.ndarray, what: str) -> None:
    v = first_non_finite(values)
    if v >= 0:
        k, j = locate(offsets, v)
        raise StrandFileError(name, f"strand {k} point {j} has a non-finite {what} ({values[v].tolist()})")
