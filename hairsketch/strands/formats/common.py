"""What every strand file format shares: the error class and checked file access."""

from __future__ import annotations

import errno
import os

import numpy as np

from hairsketch.strands.strands import Strands

__all__ = [
    "StrandFileError",
    "StrandFileNotFoundError",
    "read_file",
    "write_file",
    "file_name",
    "first_non_finite",
    "locate",
    "check_writable",
    "colors_from_vertices",
]


class StrandFileError(ValueError):
    """A strand file that cannot be read or written.

    Raised for damaged files (truncated, lying counts, non-finite numbers, bad
    signature, trailing bytes), unknown file types, and strands that a format
    cannot store. ``str(err)`` is ``"{path}: {problem}"``; both parts are
    attributes.
    """

    def __init__(self, path, problem: str):
        self.path = file_name(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __str__(self) -> str:
        return f"{self.path}: {self.problem}"

    def __reduce__(self):
        return (type(self), (self.path, self.problem))


class StrandFileNotFoundError(StrandFileError, FileNotFoundError):
    """A strand file that does not exist; also a ``FileNotFoundError``."""

    def __init__(self, path, problem: str = "no such file"):
        StrandFileError.__init__(self, path, problem)
        self.errno, self.strerror, self.filename = errno.ENOENT, problem, self.path


def file_name(path) -> str:
    """The path as the user gave it, for messages; ``"<bytes>"`` for in-memory data."""
    if path is None:
        return "<bytes>"
    return os.fsdecode(path) if isinstance(path, (str, bytes, os.PathLike)) else str(path)


def read_file(path) -> bytes:
    """The whole file; a missing or unreadable file raises a :class:`StrandFileError`."""
    try:
        with open(path, "rb") as f:
            return f.read()
    except FileNotFoundError:
        raise StrandFileNotFoundError(path) from None
    except IsADirectoryError:
        raise StrandFileError(path, "is a folder, not a strand file") from None
    except OSError as e:
        raise StrandFileError(path, f"cannot read the file ({e.strerror or e})") from e


def write_file(path, data: bytes) -> None:
    from hairsketch.fileio import atomic_write

    try:
        atomic_write(path, data)
    except FileNotFoundError:
        folder = os.path.dirname(os.fsdecode(path)) or "."
        raise StrandFileError(path, f"cannot write: the folder {folder!r} does not exist") from None
    except IsADirectoryError:
        raise StrandFileError(path, "cannot write: the path is a folder") from None
    except OSError as e:
        raise StrandFileError(path, f"cannot write the file ({e.strerror or e})") from e


def first_non_finite(values: np.ndarray) -> int:
    """Index of the first row of ``values`` (N, ...) with a NaN or inf; -1 if none."""
    finite = np.isfinite(values)
    if finite.all():
        return -1
    return int(np.argmin(finite.reshape(len(values), -1).all(axis=1)))


def locate(offsets: np.ndarray, vertex: int) -> tuple[int, int]:
    """(strand, vertex within strand) of packed vertex ``vertex``."""
    k = int(np.searchsorted(offsets, vertex, side="right")) - 1
    return k, vertex - int(offsets[k])


def check_writable(path, strands: Strands, *, colors: bool, widths: bool) -> None:
    """Refuse to write what no reader of ours would accept back: non-finite numbers."""
    v = first_non_finite(strands.points)
    if v >= 0:
        k, j = locate(strands.offsets, v)
        raise StrandFileError(path, f"cannot write: strand {k} vertex {j} has a non-finite coordinate")
    for on, name, values in ((colors, "color", strands.colors), (widths, "width", strands.widths)):
        k = first_non_finite(values) if on else -1
        if k >= 0 and name == "color" and strands.per_vertex_colors:
            k, j = locate(strands.offsets, k)
            raise StrandFileError(path, f"cannot write: strand {k} vertex {j} has a non-finite color")
        if k >= 0:
            raise StrandFileError(path, f"cannot write: strand {k} has a non-finite {name}")


def colors_from_vertices(values: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The ``Strands.colors`` of per-vertex colors read from a file.

    values : (N, 3) one color per vertex; offsets : (S + 1,)
    returns : (S, 3) when every strand's vertices share one color (files that
    hold one color per strand read back per strand), else ``values`` (N, 3)
    """
    values = np.asarray(values, dtype=np.float32).reshape(-1, 3)
    first = offsets[:-1]
    if len(values) == 0 or np.array_equal(values, np.repeat(values[first], np.diff(offsets), axis=0)):
        return values[first]
    return values
