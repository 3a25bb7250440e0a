"""The bust's derived tables (distance grids, scalp roots) kept on disk, so a first build starts fast.

Computing the signed distance grid, the growth's distance table and the
blue-noise roots takes seconds in every new process. They depend only on
the bust's mesh, so they are written once to the user's cache folder and
read back (milliseconds) by later processes::

    <cache>/bust-v<VERSION>-<hash>/<table>.npy   (or .npz for a tuple of arrays)

``<cache>`` is ``$HAIRSKETCH_CACHE_DIR``, else ``$XDG_CACHE_HOME/hairsketch``,
else ``~/.cache/hairsketch``; ``<hash>`` is the sha256 of the mesh (its
vertices and faces, i.e. the bust file's content), so an edited bust gets new
tables; ``VERSION`` goes up whenever the way a table is computed changes, so
stale tables are never read. A missing, unreadable or malformed file is
recomputed and rewritten (atomically); a cache folder that cannot be
written only costs the time. ``HAIRSKETCH_CACHE_DIR=off`` turns it off.
"""

from __future__ import annotations

import hashlib
import io
import os
from pathlib import Path

import numpy as np

from hairsketch.fileio import atomic_write

__all__ = ["VERSION", "cache_dir", "load_table", "mesh_hash", "save_table"]

VERSION = 1


def cache_dir() -> Path | None:
    """The cache folder (see the module doc); None when turned off."""
    env = os.environ.get("HAIRSKETCH_CACHE_DIR")
    if env:
        return None if env == "off" else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(base) / "hairsketch"


def mesh_hash(vertices: np.ndarray, faces: np.ndarray) -> str:
    """Hex sha256 of a mesh: vertices (V, 3) float64 and faces (F, 3) int64, little endian."""
    h = hashlib.sha256()
    for a, dtype in ((vertices, "<f8"), (faces, "<i8")):
        a = np.ascontiguousarray(a, dtype)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _path(key: str, name: str, ext: str) -> Path | None:
    root = cache_dir()
    return None if root is None else root / f"bust-v{VERSION}-{key[:32]}" / f"{name}{ext}"


def load_table(key: str, name: str):
    """The table ``name`` of the mesh ``key`` (an array, or a tuple of arrays), or None when absent."""
    for ext in (".npy", ".npz"):
        path = _path(key, name, ext)
        if path is None or not path.is_file():
            continue
        try:
            if ext == ".npy":
                return np.load(path, allow_pickle=False)
            with np.load(path, allow_pickle=False) as z:
                return tuple(z[f"a{i}"] for i in range(len(z.files)))
        except (OSError, ValueError, KeyError, EOFError):
            return None
    return None


def save_table(key: str, name: str, value) -> None:
    """Write ``value`` (an array or a tuple of arrays) as the table ``name`` of mesh ``key``."""
    tup = isinstance(value, tuple)
    path = _path(key, name, ".npz" if tup else ".npy")
    if path is None:
        return
    buf = io.BytesIO()
    if tup:
        np.savez(buf, **{f"a{i}": a for i, a in enumerate(value)})
    else:
        np.save(buf, value, allow_pickle=False)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, buf.getvalue())
    except OSError:
        pass  # the cache is an optimisation: a read-only home only costs time
