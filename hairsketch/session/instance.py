"""One autosave journal per running app, and the journals that crashed apps left behind.

Every app instance journals to a file of its own in the journal folder
(``$HAIRSKETCH_JOURNAL_DIR``, else ``$XDG_CACHE_HOME/hairsketch``, else
``~/.cache/hairsketch``)::

    autosave-<pid>-<hex>.journal   the journal (hairsketch.session.journal)
    autosave-<pid>-<hex>.lock      JSON {"pid": int, "file": str | null}: the owner and
                                   the session file the work belongs to

The lock is created first (``O_EXCL``: two instances never share a name) and
removed last. A journal is an *orphan* when its lock is gone (an app exited
on unsaved work) or names a pid that is no longer alive (a crash, kill -9):
:func:`find_orphans` lists them for the recovery prompt, whatever file the
new instance opens. Nothing here truncates a journal that is not the
caller's own; a journal that was offered and dealt with is moved aside to
``*.journal.bak`` under a name that is never taken twice.

The old single ``autosave.journal`` of earlier versions has no lock: it is
an orphan too.
"""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from hairsketch.fileio import atomic_write

__all__ = ["JournalSlot", "Orphan", "find_orphans", "journal_dir", "pid_alive", "retire"]

PREFIX = "autosave"


def journal_dir() -> Path:
    """The journal folder (see the module doc); not created here."""
    if os.environ.get("HAIRSKETCH_JOURNAL_DIR"):
        return Path(os.environ["HAIRSKETCH_JOURNAL_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(base) / "hairsketch"


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one of another user counts as alive)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def _read_lock(path: Path) -> dict | None:
    """The lock's content, None when it is missing; a damaged lock reads as ``{}``."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


class JournalSlot:
    """This instance's journal name in ``folder``, reserved by its lock file.

    ``journal`` is the path to give ``Session(journal=..., overwrite=True)``:
    the file is this instance's alone, so overwriting it loses nobody's work.
    """

    def __init__(self, folder=None):
        self.folder = Path(folder) if folder is not None else journal_dir()
        self.folder.mkdir(parents=True, exist_ok=True)
        self.pid = os.getpid()
        self.file: Path | None = None
        for _ in range(100):
            stem = f"{PREFIX}-{self.pid}-{secrets.token_hex(4)}"
            lock = self.folder / f"{stem}.lock"
            try:
                fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                continue
            os.close(fd)
            break
        else:
            raise OSError(f"{self.folder}: cannot reserve a journal name")
        self.lock, self.journal = lock, self.folder / f"{stem}.journal"
        self._write_lock()

    def _write_lock(self) -> None:
        text = json.dumps({"pid": self.pid, "file": None if self.file is None else str(self.file)})
        atomic_write(self.lock, text.encode("utf-8"))

    def set_file(self, path) -> None:
        """Remember the session file the journaled work belongs to (None: untitled)."""
        self.file = None if path is None else Path(path).resolve()
        try:
            self._write_lock()
        except OSError:
            pass  # a convenience for recovery, never worth an error

    def release(self, keep_journal: bool) -> None:
        """At exit: remove the journal (unless ``keep_journal``: unsaved work), then the lock.

        A kept journal has no lock any more: the next start offers it back.
        """
        if not keep_journal:
            self.journal.unlink(missing_ok=True)
        self.lock.unlink(missing_ok=True)


@dataclass(frozen=True)
class Orphan:
    """A journal no running instance owns."""

    journal: Path
    lock: Path
    pid: int | None
    """The pid that wrote it (None when the lock is gone)."""
    file: Path | None
    """The session file its work belongs to, when the lock recorded one."""

    @property
    def mtime(self) -> float:
        try:
            return self.journal.stat().st_mtime
        except OSError:
            return 0.0


def find_orphans(folder=None, exclude=()) -> list[Orphan]:
    """The orphaned journals in ``folder`` (see the module doc), oldest first.

    exclude : journal paths never to list (the caller's own)
    """
    folder = Path(folder) if folder is not None else journal_dir()
    skip = {Path(p).resolve() for p in exclude}
    out = []
    for journal in sorted(folder.glob(f"{PREFIX}*.journal")):
        if journal.resolve() in skip or not journal.is_file():
            continue
        lock = journal.with_suffix(".lock")
        data = _read_lock(lock)
        pid = data.get("pid") if data else None
        pid = pid if isinstance(pid, int) and not isinstance(pid, bool) else None
        if data is not None and pid is not None and pid_alive(pid) and pid != os.getpid():
            continue  # another instance is running and writing it
        if data is not None and pid == os.getpid():
            continue  # one of this process's own (a second window in tests)
        file = data.get("file") if data else None
        out.append(Orphan(journal, lock, pid, Path(file) if isinstance(file, str) else None))
    return sorted(out, key=lambda o: o.mtime)


def retire(orphan: Orphan) -> Path | None:
    """Move an orphan's journal aside to a new ``*.journal.bak`` name and drop its lock.

    returns : the backup's path (None when the journal had gone already)
    """
    for i in range(1000):
        bak = orphan.journal.with_name(orphan.journal.name + (".bak" if i == 0 else f".{i}.bak"))
        try:
            os.link(orphan.journal, bak)  # fails when taken: a backup is never overwritten
        except FileExistsError:
            continue
        except FileNotFoundError:
            bak = None
            break
        except OSError:  # no hard links here: a rename that checks first
            if bak.exists():
                continue
            os.replace(orphan.journal, bak)
            break
        orphan.journal.unlink(missing_ok=True)
        break
    else:
        raise OSError(f"{orphan.journal}: too many backups")
    orphan.lock.unlink(missing_ok=True)
    return bak
