"""Atomic file writes: a temporary file in the same folder, fsync, then rename.

A crash or a kill mid-write leaves the previous file intact, never a torn one.

- Replacing a file keeps its mode (and its owner and group where the process
  may set them); a new file gets the usual permissions (0o666 less the umask).
- Writing through a symlink writes its target (the link stays a link).
- The temporary file is ``.NAME.PID.XXXX.tmp`` next to the target; temporary
  files of the same target left by a process that no longer runs (a kill, a
  crash) are removed at the next write, as are those older than a day in
  the older ``.NAME.XXXX.tmp`` form. :func:`temp_folder` does the same for
  ``hairsketch-PID-*`` folders in the system temporary folder.
- Inside :func:`transaction`, writes are staged: each output is complete on
  disk under its temporary name, and all are renamed into place only when the
  block ends without an error; on an error none is, and the temporary files
  go. A command that fails thus leaves no partial outputs.
- Problems raise :class:`OutputFileError`, a ``ValueError`` (and
  ``OSError``-free) naming the user's path, never the temporary file.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_write", "PathError", "OutputFileError", "transaction", "temp_folder", "check_output"]

_STALE_AGE = 24 * 3600  #: seconds after which a temporary file without a pid counts as stale
_staged: contextvars.ContextVar[list | None] = contextvars.ContextVar("hairsketch_staged", default=None)


class PathError(ValueError):
    """A file the user named and what is wrong with it: ``str(err)`` is ``"{path}: {problem}"``,
    both parts attributes; it pickles (worker processes) as it was raised. The base of the output,
    strand-file and session-file errors."""

    def __init__(self, path, problem: str):
        self.path = self.path_name(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    @staticmethod
    def path_name(path) -> str:
        """The path as the user gave it, for messages."""
        return os.fsdecode(path) if isinstance(path, (str, bytes, os.PathLike)) else str(path)

    def __str__(self) -> str:
        return f"{self.path}: {self.problem}"

    def __reduce__(self):
        return (type(self), (self.path, self.problem))


class OutputFileError(PathError):
    """An output file that cannot be written; ``str(err)`` is ``"{path}: {problem}"``."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _clean_stale(parent: Path, name: str) -> None:
    """Remove temporary files of ``name`` in ``parent`` left by dead processes (or over a day old)."""
    pattern = re.compile(rf"^\.{re.escape(name)}\.(?:(\d+)\.)?[A-Za-z0-9_]+\.tmp$")
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return
    now = time.time()
    for e in entries:
        m = pattern.match(e.name)
        if not m:
            continue
        try:
            stale = not _alive(int(m.group(1))) if m.group(1) else now - e.stat().st_mtime > _STALE_AGE
            if stale and e.is_file(follow_symlinks=False):
                os.unlink(e.path)
        except OSError:
            pass


def _target(path: Path) -> Path:
    """The file a write to ``path`` replaces: the final target of a symlink chain."""
    if path.is_symlink():
        return Path(os.path.realpath(path))
    return path


def check_output(path) -> Path:
    """Refuse, before any work, an output whose folder is missing or that is a folder."""
    path = Path(path)
    target = _target(path)
    parent = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise OutputFileError(path, "cannot write: the path is a folder")
    if not parent.is_dir():
        raise OutputFileError(path, f"cannot write: the folder '{parent}' does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputFileError(path, f"cannot write: the folder '{parent}' is not writable")
    return target


def atomic_write(path: str | os.PathLike, content: bytes | Callable[[BinaryIO], object]) -> Path:
    """Write ``content`` (bytes, or a function writing to a binary file) to ``path`` atomically.

    See the module notes for modes, symlinks, stale temporary files and
    :func:`transaction`. Returns ``path``.
    """
    path = Path(path)
    target = check_output(path)
    parent = target.parent if str(target.parent) else Path(".")
    _clean_stale(parent, target.name)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".tmp", dir=parent)
    except OSError as e:
        raise OutputFileError(path, f"cannot write the file ({e.strerror or e})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            if isinstance(content, (bytes, bytearray, memoryview)):
                f.write(content)
            else:
                content(f)
            f.flush()
            os.fsync(f.fileno())
        _copy_mode(tmp, target)
        staged = _staged.get()
        if staged is not None:
            staged.append((tmp, target, path))
        else:
            os.replace(tmp, target)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise OutputFileError(path, f"cannot write the file ({e.strerror or e})") from e
        raise
    return path


def _copy_mode(tmp: str, target: Path) -> None:
    """Give ``tmp`` the mode and owner of the file it replaces, or the umask's default."""
    try:
        st = os.stat(target)
    except FileNotFoundError:
        os.chmod(tmp, 0o666 & ~_umask())
        return
    os.chmod(tmp, st.st_mode & 0o7777)
    if hasattr(os, "chown"):
        with contextlib.suppress(OSError):  # only root may give a file away
            os.chown(tmp, st.st_uid, st.st_gid)


@contextlib.contextmanager
def transaction() -> Iterator[None]:
    """Stage every :func:`atomic_write` inside the block; rename all at its end, none on an error."""
    outer = _staged.get()
    if outer is not None:  # nested: the outermost block commits
        yield
        return
    staged: list = []
    token = _staged.set(staged)
    try:
        yield
    except BaseException:
        _staged.reset(token)
        for tmp, _, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise
    _staged.reset(token)
    for i, (tmp, target, path) in enumerate(staged):
        try:
            os.replace(tmp, target)
        except OSError as e:
            for t, _, _ in staged[i:]:
                with contextlib.suppress(OSError):
                    os.unlink(t)
            raise OutputFileError(path, f"cannot write the file ({e.strerror or e})") from None


@contextlib.contextmanager
def temp_folder() -> Iterator[str]:
    """A private temporary folder ``hairsketch-PID-*``, removed at the end; stale ones of dead
    processes (a kill) are removed first."""
    base = tempfile.gettempdir()
    with contextlib.suppress(OSError):
        for e in os.scandir(base):
            m = re.match(r"^hairsketch-(\d+)-", e.name)
            if m and not _alive(int(m.group(1))) and e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path, ignore_errors=True)
    folder = tempfile.mkdtemp(prefix=f"hairsketch-{os.getpid()}-")
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
