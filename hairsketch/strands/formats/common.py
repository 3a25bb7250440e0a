"""What every strand file format shares: the error class and checked file access."""

from __future__ import annotations

import errno

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.fileio import PathError

__all__ = [
    "StrandFileError",
    "StrandFileNotFoundError",
    "read_file",
    "write_file",
    "file_name",
    "first_non_finite",
    "locate",
    "check_writable",
    "check_counts",
    "colors_from_vertices",
    "linear_to_srgb",
    "srgb_to_linear",
]


class StrandFileError(PathError):
    """A strand file that cannot be read or written.

    Raised for damaged files (truncated, lying counts, non-finite numbers, bad
    signature, trailing bytes), unknown file types, and strands that a format
    cannot store. ``str(err)`` is ``"{path}: {problem}"``; both parts are
    attributes; in-memory data is ``"<bytes>"`` (:func:`file_name`).
    """

    @staticmethod
    def path_name(path) -> str:
        return file_name(path)


class StrandFileNotFoundError(StrandFileError, FileNotFoundError):
    """A strand file that does not exist; also a ``FileNotFoundError``."""

    def __init__(self, path, problem: str = "no such file"):
        StrandFileError.__init__(self, path, problem)
        self.errno, self.strerror, self.filename = errno.ENOENT, problem, self.path


def file_name(path) -> str:
    """The path as the user gave it, for messages; ``"<bytes>"`` for in-memory data."""
    return "<bytes>" if path is None else PathError.path_name(path)


def read_file(path, **budget) -> bytes:
    """The whole file; a missing, unreadable or over-budget file raises a :class:`StrandFileError`
    (``budget``: see :func:`read_input`)."""
    return read_input(path, **budget)


def write_file(path, data) -> None:
    """Write ``data`` (bytes, or a function writing to a binary file) atomically (``fileio``)."""
    from hairsketch.fileio import OutputFileError, atomic_write

    try:
        atomic_write(path, data)
    except OutputFileError as e:
        raise StrandFileError(path, e.problem) from None


def read_input(path, *, per_point: int = 0, per_strand: int = 0, fixed: int = 0, text: bool = False) -> bytes:
    """The whole strand file, refused before reading when over ``HAIRSKETCH_MAX_FILE_BYTES`` or, for a
    binary format of ``fixed + per_strand * S + per_point * P`` bytes, over what the points and
    strands limits allow; ``text``: binary (NUL) content is refused from the first 4 KiB."""
    from hairsketch.limits import limit
    from hairsketch.limits import read_input as read_limited

    cap = None
    if per_point:
        cap = fixed + per_strand * limit("strands") + per_point * limit("points")
    return read_limited(path, _error, "strand" if not text else "OBJ", max_bytes=cap, text=text)


def _error(path, problem: str) -> StrandFileError:
    return StrandFileNotFoundError(path) if problem == "no such file" else StrandFileError(path, problem)


def check_counts(path, strands: int, points: int, where: str = "") -> None:
    """Refuse a strand set over the strand or point budget (``hairsketch.limits``), before allocating."""
    from hairsketch.limits import limit, over

    at = f"{where}: " if where else ""
    if strands > limit("strands"):
        raise StrandFileError(path, at + over("strands", strands, "holds"))
    if points > limit("points"):
        raise StrandFileError(path, at + over("points", points, "holds"))


def linear_to_srgb(c: np.ndarray, dtype=np.float32) -> np.ndarray:
    """Linear RGB in [0, 1] (...) to sRGB-encoded values, the IEC 61966-2-1 curve (``dtype``);
    values outside [0, 1] are clipped first."""
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055).astype(dtype)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """sRGB-encoded values (..., 3) to linear RGB (float64); the inverse of :func:`linear_to_srgb`."""
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.0) + 0.055) / 1.055) ** 2.4)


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
