"""Load and save strands by file extension.

=========  ==========================  ====================================
extension  format                      what it stores
=========  ==========================  ====================================
``.data``  USC-HairSalon               positions
``.hair``  cyHair                      positions, widths, colors
``.obj``   OBJ polylines (``v``/``l``)  positions, colors
``.abc``   Alembic curves (Unreal      positions, widths, colors
           groom attributes)
``.usda``  USD BasisCurves (text;      positions, widths, colors
``.usdc``  ``.usdc`` and ``.usd``
``.usd``   binary)
=========  ==========================  ====================================

``.abc`` needs the optional package ``alembic3d`` (``hairsketch[abc]``), the
USD types ``usd-core`` (``hairsketch[usd]``); both are imported on use, and
using one that is missing raises :class:`StrandFileError` naming the package.

Extensions match case-insensitively. What a format does not store reads back
as the :class:`Strands` defaults. Every problem with a file (missing,
damaged, unknown type, strands the format cannot hold) raises
:class:`StrandFileError`, a ``ValueError`` whose message starts with the path.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

from hairsketch.core.strands import Strands
from hairsketch.strands.formats import (
    StrandFileError,
    StrandFileNotFoundError,
    decode_data,
    decode_hair,
    decode_obj,
    encode_data,
    encode_hair,
    encode_obj,
    read_data,
    read_hair,
    read_obj,
    write_data,
    write_hair,
    write_obj,
)
from hairsketch.strands.formats.alembic import read_abc, write_abc
from hairsketch.strands.formats.usd import read_usd, write_usd

__all__ = [
    "FORMATS",
    "StrandFileError",
    "StrandFileNotFoundError",
    "load_strands",
    "save_strands",
    "supported_extensions",
    "decode_data",
    "encode_data",
    "read_data",
    "write_data",
    "decode_hair",
    "encode_hair",
    "read_hair",
    "write_hair",
    "decode_obj",
    "encode_obj",
    "read_obj",
    "write_obj",
    "read_abc",
    "write_abc",
    "read_usd",
    "write_usd",
]


@dataclass(frozen=True)
class StrandFormat:
    """One file format: its reader, its writer and the options each accepts."""

    name: str
    read: Callable[..., Strands]
    write: Callable[..., None]
    read_options: tuple[str, ...] = ()
    write_options: tuple[str, ...] = ()


FORMATS: dict[str, StrandFormat] = {
    ".data": StrandFormat("USC-HairSalon", read_data, write_data, read_options=("min_vertices",)),
    ".hair": StrandFormat("cyHair", read_hair, write_hair),
    ".obj": StrandFormat("OBJ polylines", read_obj, write_obj, write_options=("colors",)),
    ".abc": StrandFormat("Alembic curves", read_abc, write_abc),
    ".usda": StrandFormat("USD BasisCurves", read_usd, write_usd),
    ".usdc": StrandFormat("USD BasisCurves", read_usd, write_usd),
    ".usd": StrandFormat("USD BasisCurves", read_usd, write_usd),
}


def supported_extensions() -> tuple[str, ...]:
    return tuple(FORMATS)


def load_strands(path, **options) -> Strands:
    """Read strands, the format chosen by the extension.

    ``options`` go to the format's reader: ``.data`` takes ``min_vertices``
    (see :func:`read_data`).
    """
    fmt = _format(path)
    _check_options(path, fmt, options, fmt.read_options, "reading")
    return fmt.read(path, **options)


def save_strands(path, strands: Strands, **options) -> None:
    """Write strands, the format chosen by the extension.

    ``options`` go to the format's writer: ``.obj`` takes ``colors`` (bool).
    """
    if not isinstance(strands, Strands):
        raise TypeError(f"save_strands needs a Strands, got {type(strands).__name__}")
    fmt = _format(path)
    _check_options(path, fmt, options, fmt.write_options, "writing")
    fmt.write(path, strands, **options)


def _format(path) -> StrandFormat:
    ext = os.path.splitext(os.fsdecode(path))[1].lower()
    fmt = FORMATS.get(ext)
    if fmt is None:
        known = ", ".join(f"{e} ({f.name})" for e, f in FORMATS.items())
        what = f"extension {ext!r}" if ext else "no extension"
        raise StrandFileError(path, f"unknown strand file type ({what}); supported: {known}")
    return fmt


def _check_options(path, fmt: StrandFormat, options: dict, allowed: tuple[str, ...], doing: str) -> None:
    extra = sorted(set(options) - set(allowed))
    if extra:
        takes = ", ".join(allowed) if allowed else "none"
        raise ValueError(
            f"{os.fsdecode(path)}: {doing} {fmt.name} takes no option {extra[0]!r} (options: {takes})"
        )
