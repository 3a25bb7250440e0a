"""The memory budget of every input: limits checked before anything is allocated from a file.

Each limit has a default and an environment variable that raises (or lowers)
it; :func:`limit` reads the variable at each call, so a test or a user can set
it for one run. Over a limit, readers raise their family's error with
:func:`over` as the problem: it names the limit, the value found and how to
raise it. The table of limits and what each reader checks, in order, is in
docs/SECURITY.md.

=============================  ==============================  ====================
limit                          environment variable            default
=============================  ==============================  ====================
points per strand set          ``HAIRSKETCH_MAX_POINTS``       10,000,000
strands per strand set         ``HAIRSKETCH_MAX_STRANDS``      1,000,000
bytes of one input file        ``HAIRSKETCH_MAX_FILE_BYTES``   1 GiB
bytes of a sketch.json         ``HAIRSKETCH_MAX_SKETCH_BYTES`` 32 MiB
bytes of one decoded array     ``HAIRSKETCH_MAX_ARRAY_BYTES``  128 MiB (10 M points)
decoded bytes of a session     ``HAIRSKETCH_MAX_SESSION_BYTES`` 1 GiB
msgpack objects of a session   ``HAIRSKETCH_MAX_OBJECTS``      4,000,000
growth roots                   ``HAIRSKETCH_MAX_ROOTS``        1,000,000
image zoom (``maps --scale``)  ``HAIRSKETCH_MAX_SCALE``        16
=============================  ==============================  ====================
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass

__all__ = ["brief", "InputWarning", "LIMITS", "Limit", "limit", "over", "read_input", "SIGNATURES", "sniff"]


class InputWarning(UserWarning):
    """An input that reads, but not as its author likely meant (the CLI prints it as one line)."""


@dataclass(frozen=True)
class Limit:
    key: str
    env: str
    default: int
    what: str  #: what is counted, plural ("points", "bytes")


LIMITS: dict[str, Limit] = {
    lim.key: lim
    for lim in (
        Limit("points", "HAIRSKETCH_MAX_POINTS", 10_000_000, "points"),
        Limit("strands", "HAIRSKETCH_MAX_STRANDS", 1_000_000, "strands"),
        Limit("file_bytes", "HAIRSKETCH_MAX_FILE_BYTES", 2**30, "bytes"),
        Limit("sketch_bytes", "HAIRSKETCH_MAX_SKETCH_BYTES", 32 * 2**20, "bytes"),
        Limit("array_bytes", "HAIRSKETCH_MAX_ARRAY_BYTES", 128 * 2**20, "bytes"),
        Limit("session_bytes", "HAIRSKETCH_MAX_SESSION_BYTES", 2**30, "bytes"),
        Limit("objects", "HAIRSKETCH_MAX_OBJECTS", 4_000_000, "msgpack objects"),
        Limit("roots", "HAIRSKETCH_MAX_ROOTS", 1_000_000, "roots"),
        Limit("scale", "HAIRSKETCH_MAX_SCALE", 16, "x zoom"),
    )
}


def limit(key: str) -> int:
    """The value of limit ``key``: its environment variable when set (an integer), else the default."""
    lim = LIMITS[key]
    text = os.environ.get(lim.env, "").strip().replace("_", "")
    if text:
        try:
            value = int(text)
        except ValueError:
            raise ValueError(f"{lim.env}={os.environ[lim.env]!r} is not an integer") from None
        if value < 1:
            raise ValueError(f"{lim.env}={value} must be at least 1")
        return value
    return lim.default


def over(key: str, found: int, where: str = "") -> str:
    """The problem text for ``found`` above limit ``key``: names the limit and how to raise it."""
    lim = LIMITS[key]
    what = f"{where} " if where else ""
    return (
        f"{what}{found:,} {lim.what}, over the limit of {limit(key):,} "
        f"(raise it with the environment variable {lim.env})"
    )


#: First bytes of file types that users hand us by mistake; :func:`sniff` names them.
SIGNATURES: tuple[tuple[bytes, str], ...] = (
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF8", "a GIF image"),
    (b"PK\x03\x04", "a zip archive (.npz, .pt)"),
    (b"PK\x05\x06", "an empty zip archive"),
    (b"HAIRSESS", "a hairsketch session"),
    (b"HAIRJRNL", "a hairsketch journal"),
    (b"HAIR", "a cyHair .hair file"),
    (b"\x93NUMPY", "a numpy .npy array"),
    (b"MATLAB", "a MATLAB .mat file"),
    (b"\x89HDF", "an HDF5 file"),
    (b"PXR-USDC", "a binary USD file"),
    (b"#usda", "a text USD file"),
    (b"Ogawa", "an Alembic archive"),
    (b"%PDF", "a PDF document"),
    (b"\x1f\x8b", "a gzip file"),
    (b"\x80", "a Python pickle"),
)


def sniff(head: bytes) -> str | None:
    """What the first bytes ``head`` say the file is, or None when they say nothing we know."""
    for sig, what in SIGNATURES:
        if head.startswith(sig):
            return what
    return None


def read_input(
    path,
    error,
    what: str,
    *,
    key: str = "file_bytes",
    magic: bytes | tuple[bytes, ...] | None = None,
    max_bytes: int | None = None,
    text: bool = False,
) -> bytes:
    """The bytes of the input file ``path``, refused before any large read when over limit ``key``.

    ``error(path, problem)`` makes the family's error. The checks, in order:
    exists, is a regular file (not a folder or a device), size from ``fstat``
    within the limit, then (with ``magic``) the signature from the first
    bytes, and only then the rest, read in chunks so a file that grows
    meanwhile cannot take more than the limit.
    """
    cap = limit(key) if max_bytes is None else min(limit(key), max_bytes)
    try:
        f = open(path, "rb")
    except FileNotFoundError:
        raise error(path, "no such file") from None
    except IsADirectoryError:
        raise error(path, f"is a folder, not a {what} file") from None
    except OSError as e:
        raise error(path, f"cannot read the file ({e.strerror or e})") from None
    with f:
        st = os.fstat(f.fileno())
        if stat.S_ISDIR(st.st_mode):
            raise error(path, f"is a folder, not a {what} file")
        if not stat.S_ISREG(st.st_mode):
            raise error(path, f"is not a regular file (a device, pipe or socket), not a {what} file")
        if st.st_size > cap:
            if cap < limit(key):  # a budget from other limits (points, strands)
                raise error(
                    path,
                    f"the file has {st.st_size:,} bytes, more than the {cap:,} that the "
                    f"points and strands limits allow (HAIRSKETCH_MAX_POINTS, HAIRSKETCH_MAX_STRANDS)",
                )
            raise error(path, over(key, st.st_size, "the file has"))
        if text:
            peek = f.read(4096)
            f.seek(0)
            if b"\0" in peek:
                found = sniff(peek)
                raise error(
                    path,
                    f"holds binary data (NUL bytes), not {what} text" + (f": it is {found}" if found else ""),
                )
        if magic is not None:
            magics = (magic,) if isinstance(magic, bytes) else tuple(magic)
            head = f.read(max(map(len, magics)))
            if not any(head.startswith(m) for m in magics):
                raise error(path, not_a(what, head, magics[0]))
        else:
            head = b""
        chunks, total = [head], len(head)
        while True:
            chunk = f.read(min(1 << 24, cap + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > cap:
                raise error(path, over(key, total, "the file has more than"))
        return b"".join(chunks)


def not_a(what: str, head: bytes, magic: bytes | None = None) -> str:
    """'not a WHAT file (it is a PNG image)' from the first bytes ``head``."""
    if not head:
        return f"the file is empty, not a {what} file"
    if magic is not None and len(head) < len(magic) and magic.startswith(head):
        return f"truncated: the file ends inside the {what} signature"
    found = sniff(head)
    tail = f"it is {found}" if found else f"it does not start with {magic!r}" if magic else "unknown content"
    return f"not a {what} file (bad signature: {tail})"


def brief(x, width: int = 60) -> str:
    """A one-line, bounded ``repr`` of a value from a file, for error messages (arrays by shape)."""
    import numpy as np

    if isinstance(x, np.ndarray):
        return f"an array of shape {list(x.shape)} {x.dtype}"
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) >= 10**20:
        return f"an int of {len(str(abs(x)))} digits"
    if isinstance(x, (list, tuple)) and any(isinstance(v, np.ndarray) for v in x):
        return "[" + ", ".join(brief(v, width) for v in x[:4]) + (", ...]" if len(x) > 4 else "]")
    text = " ".join(repr(x).split())
    return text if len(text) <= width else text[: width - 3] + "..."
