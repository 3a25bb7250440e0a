"""Reading ``.npz`` members within a budget: sizes and shapes checked before anything inflates.

``np.load`` trusts a member's ``.npy`` header: a small file can declare (and
inflate to) gigabytes, and an unneeded member is never looked at before it
costs memory. :func:`read_npz` checks, in order: the file (exists, a regular
file, within ``HAIRSKETCH_MAX_FILE_BYTES``), the zip signature (a PNG is named
as one, never passed to numpy, whose error advises loading unsafely), each
wanted member's uncompressed size in the zip directory and its ``.npy``
header (dtype, no objects, shape) against ``HAIRSKETCH_MAX_ARRAY_BYTES``;
only then it reads exactly the bytes the header declares.
"""

from __future__ import annotations

import math
import os
import stat
import zipfile
from collections.abc import Callable

import numpy as np

from hairsketch.limits import limit, not_a, over

__all__ = ["read_npz"]


def read_npz(path, keys: tuple[str, ...], error: Callable[[object, str], Exception], what: str) -> dict:
    """The arrays ``keys`` of the ``.npz`` at ``path``; ``error(path, problem)`` makes the failure.

    Members other than ``keys`` are never read. A missing key is an error.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(path, "no such file") from None
    except OSError as e:
        raise error(path, f"cannot read the file ({e.strerror or e})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(path, f"is a folder, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise error(path, f"is not a regular file, not a {what} file")
    if st.st_size > limit("file_bytes"):
        raise error(path, over("file_bytes", st.st_size, "the file has"))
    with open(path, "rb") as f:
        head = f.read(8)
    if not head.startswith(b"PK"):
        raise error(path, not_a(f"{what} .npz", head, b"PK\x03\x04"))
    cap = limit("array_bytes")
    out = {}
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            for key in keys:
                member = f"{key}.npy"
                if member not in names:
                    raise error(path, f"not a {what} file: no array {key!r} (holds {_listing(names)})")
                info = z.getinfo(member)
                if info.file_size > cap + 4096:
                    raise error(path, over("array_bytes", info.file_size, f"member {member} inflates to"))
                with z.open(member) as m:
                    out[key] = _read_member(m, path, key, cap, error)
    except zipfile.BadZipFile as e:
        raise error(path, f"not a {what} .npz file (a damaged zip archive: {e})") from None
    except (OSError, EOFError, ValueError) as e:
        if isinstance(e, type(error(path, ""))):
            raise
        raise error(path, f"a damaged {what} .npz file ({e or type(e).__name__})") from None
    return out


def _read_member(m, path, key: str, cap: int, error) -> np.ndarray:
    fmt = np.lib.format
    try:
        version = fmt.read_magic(m)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(m)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = fmt.read_array_header_2_0(m)
        else:
            raise ValueError(f"unknown .npy version {version}")
    except ValueError as e:
        raise error(path, f"array {key!r} has a bad .npy header ({e})") from None
    if dtype.hasobject or dtype.fields is not None:
        raise error(path, f"array {key!r} holds Python objects or records ({dtype}), which are never loaded")
    nbytes = dtype.itemsize * math.prod(shape)
    if nbytes > cap:
        raise error(path, over("array_bytes", nbytes, f"array {key!r} of shape {list(shape)} {dtype} needs"))
    data = m.read(nbytes)
    if len(data) != nbytes:
        raise error(path, f"array {key!r} is truncated: {len(data)} of {nbytes} bytes")
    a = np.frombuffer(data, dtype=dtype)
    return a.reshape(shape[::-1]).T if fortran else a.reshape(shape)


def _listing(names: set[str]) -> str:
    shown = sorted(n.removesuffix(".npy") for n in names)[:8]
    return ", ".join(shown) if shown else "nothing"
