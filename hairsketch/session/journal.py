"""The autosave journal: an append-only file of checked records, so a crash loses at most one step.

Layout (docs/SESSION_FORMAT.md): ``b"HAIRJRNL"``, then records, each
``uint32 LE length n | 32-byte sha256 of the payload | n-byte msgpack payload``.
Record 0 is the header ``{"format": "hairsketch.journal", "version": 1, "meta": {...}}``;
then ``{"type": "append", "at": i, "op": {...}}`` (drop the operations from
``i`` on, append ``op``, cursor = i + 1) and ``{"type": "cursor", "cursor": c}``.
Every record is flushed and fsynced before :meth:`Journal.append` returns, unless
:meth:`Journal.write_behind` was called (the app does): then each record is encoded,
written and fsynced on a thread of the journal's own, in order, and ``append`` returns
at once. Records stay whole either way (a crash mid-write leaves a torn tail, which
recovery ignores); a crash loses only the steps still queued, a fraction of a second's.
:meth:`Journal.flush` waits for them, :meth:`Journal.close` writes them all first, and a
failed write is raised by the next call. :meth:`Journal.hold` keeps the writer waiting a
moment (at most ``HOLD_MAX_S``; the app holds it while it shows a new hair, whose record's
encoding would share the CPU with those frames) until :meth:`Journal.release`.
"""

from __future__ import annotations

import hashlib
import os
import queue
import struct
import threading

from hairsketch.session.fileformat import (
    MAGIC,
    MAX_OPERATIONS,
    ZLIB_LEVEL,
    SessionFileError,
    SessionFileNotFoundError,
    _check_document,
    _check_op,
    _Emitter,
    _hash_of,
    _op,
    check_cursor,
    unpack_all,
)

__all__ = ["JOURNAL_MAGIC", "JOURNAL_FORMAT", "JOURNAL_VERSION", "Journal", "recover_journal"]

HOLD_MAX_S = 2.0  # the longest Journal.hold keeps a record from the disk

JOURNAL_MAGIC = b"HAIRJRNL"
JOURNAL_FORMAT = "hairsketch.journal"
JOURNAL_VERSION = 1
_HEAD = struct.Struct("<I32s")  # payload length, sha256 of the payload


def _record(payload: dict, name: str, path: str, level: int) -> bytes:
    """One framed record; ``path`` labels the payload's values in error messages."""
    chunks: list = []
    e = _Emitter(chunks.append, name, canonical=False, level=level)
    e.write(e.headers.pack_map_header(len(payload)))
    for k, v in payload.items():
        e.key(k)
        e.value(v, path if k in ("op", "meta") else k, -1 if k == "op" else 0)
    body = b"".join(chunks)
    if len(body) >= 2**32:
        raise SessionFileError(name, f"a journal record of {len(body)} bytes is over the 4 GiB record limit")
    return _HEAD.pack(len(body), hashlib.sha256(body).digest()) + body


def _fsync_folder(path) -> None:
    try:
        fd = os.open(os.path.dirname(os.path.abspath(path)), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class Journal:
    """An open autosave journal; build one with :meth:`create` or :meth:`from_document`.

    It mirrors the document it has written: ``append`` drops the operations
    after the cursor (the redo branch), appends and moves the cursor past the
    new operation; ``set_cursor`` journals an undo or redo.
    """

    def __init__(self, path, file, meta: dict, level: int):
        self.path, self.name = path, os.fsdecode(path)
        self.meta, self.level = meta, level
        self._file, self._end, self._broken = file, file.tell(), None
        self._ops: list[dict] = []
        self._cursor = 0
        self._queue: queue.Queue | None = None  # records waiting for the writer thread (write_behind)
        self._writer: threading.Thread | None = None
        self._failure: SessionFileError | None = None
        self._go = threading.Event()  # clear while held (hold): the writer waits, at most HOLD_MAX_S
        self._go.set()

    @classmethod
    def create(cls, path, meta: dict, *, overwrite: bool = False, level: int = ZLIB_LEVEL) -> Journal:
        """Start a journal at ``path`` for an empty session; an existing file is kept unless ``overwrite``."""
        name = os.fsdecode(path)
        if not isinstance(meta, dict):
            raise SessionFileError(name, f"meta: must be a dict, got {type(meta).__name__}")
        header = {"format": JOURNAL_FORMAT, "version": JOURNAL_VERSION, "meta": meta}
        head = _record(header, name, "meta", level)
        try:
            file = open(path, "wb" if overwrite else "xb", buffering=0)  # noqa: SIM115 (kept open)
        except FileExistsError:
            problem = "a journal exists here already (recover it with recover_journal or pass overwrite=True)"
            raise SessionFileError(name, problem) from None
        except FileNotFoundError:
            raise SessionFileError(name, "cannot create the journal: its folder does not exist") from None
        except IsADirectoryError:
            raise SessionFileError(name, "cannot create the journal: the path is a folder") from None
        except OSError as e:
            raise SessionFileError(name, f"cannot create the journal ({e.strerror or e})") from e
        journal = cls(path, file, meta, level)
        journal._write(JOURNAL_MAGIC + head)
        _fsync_folder(path)
        return journal

    @classmethod
    def from_document(cls, path, doc: dict, *, overwrite: bool = False, level: int = ZLIB_LEVEL) -> Journal:
        """Start a journal holding ``doc`` (a session loaded from a file), with a single fsync."""
        name = os.fsdecode(path)
        _check_document(doc, name)
        records = [
            _record({"type": "append", "at": i, "op": _op(op)}, name, f"operations[{i}]", level)
            for i, op in enumerate(doc["operations"])
        ]  # every check before the file is created
        records.append(_record({"type": "cursor", "cursor": doc["cursor"]}, name, "", level))
        journal = cls.create(path, doc["meta"], overwrite=overwrite, level=level)
        journal._write(b"".join(records))
        journal._ops, journal._cursor = list(doc["operations"]), doc["cursor"]
        return journal

    @property
    def cursor(self) -> int:
        return self._cursor

    @property
    def closed(self) -> bool:
        return self._file.closed

    def document(self) -> dict:
        """The document journaled so far (operations by reference)."""
        return {"meta": self.meta, "cursor": self._cursor, "operations": list(self._ops)}

    def append(self, op: dict) -> None:
        """Journal a new operation at the cursor (dropping the redo branch)."""
        self._check_open()
        _check_op(op, "operation", self.name)
        if self._cursor >= MAX_OPERATIONS:
            raise SessionFileError(self.name, f"the session holds {MAX_OPERATIONS} operations (the limit)")
        record = {"type": "append", "at": self._cursor, "op": _op(op)}
        self._submit(lambda: _record(record, self.name, "operation", self.level))
        self._ops[self._cursor :] = [op]
        self._cursor = len(self._ops)

    def set_cursor(self, cursor: int) -> None:
        """Journal an undo or redo: the first ``cursor`` operations are applied."""
        self._check_open()
        check_cursor(cursor, len(self._ops), self.name)
        self._submit(lambda: _record({"type": "cursor", "cursor": cursor}, self.name, "", self.level))
        self._cursor = cursor

    def write_behind(self) -> None:
        """From now on encode, write and fsync each record on a thread, in order (see the module
        doc): ``append`` and ``set_cursor`` return at once. Operations handed to it must not change
        afterwards (sessions never change theirs)."""
        self._check_open()
        if self._writer is None:
            self._queue = queue.Queue()
            self._writer = threading.Thread(target=self._drain, name="hairsketch-journal", daemon=True)
            self._writer.start()

    def hold(self) -> None:
        """Keep the writer thread from writing the records handed over from now on until
        :meth:`release`, :meth:`flush` or :meth:`close`, or HOLD_MAX_S seconds at most (a crash in
        that time loses them, as it loses any record still queued); a no-op without write_behind."""
        if self._writer is not None:
            self._go.clear()

    def release(self) -> None:
        """Let the writer go on (see :meth:`hold`)."""
        self._go.set()

    def flush(self) -> None:
        """Wait until every record handed over is on disk; raises the SessionFileError of a failed write."""
        self._go.set()
        if self._queue is not None:
            self._queue.join()
        if self._failure is not None:
            raise self._failure

    @property
    def pending(self) -> int:
        """Records handed over and not yet on disk (0 without :meth:`write_behind`)."""
        return 0 if self._queue is None else self._queue.unfinished_tasks

    def close(self) -> None:
        """Write what is queued, then close the file (a failed write is not raised here: it was or
        will be seen by ``flush``)."""
        if self._writer is not None:
            self._go.set()
            self._queue.put(None)
            self._writer.join()
            self._writer = None
        self._file.close()

    def _submit(self, encode) -> None:
        """Write the record ``encode()`` returns, now or on the writer thread."""
        if self._queue is None:
            self._write(encode())
        else:
            self._queue.put(encode)

    def _drain(self) -> None:
        while True:
            encode = self._queue.get()
            if not self._go.wait(HOLD_MAX_S):
                self._go.set()  # held too long: write (a hold never keeps records back for good)
            try:
                if encode is None:
                    return
                if self._failure is None:  # after a failure nothing more is written: records stay in order
                    self._write(encode())
            except SessionFileError as e:
                self._failure = e
            except Exception as e:  # noqa: BLE001 (an encoding bug: reported by the next call, not lost)
                self._failure = SessionFileError(self.name, f"cannot write the journal ({e})")
            finally:
                self._queue.task_done()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._file.closed:
            raise ValueError(f"{self.name}: the journal is closed")
        if self._broken:
            raise SessionFileError(self.name, f"the journal cannot be written any more ({self._broken})")
        if self._failure is not None:
            raise self._failure

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        try:
            while view:
                view = view[self._file.write(view) :]
            os.fsync(self._file.fileno())
        except OSError as e:
            try:  # take back the partial record so later records stay readable
                os.ftruncate(self._file.fileno(), self._end)
                self._file.seek(self._end)
            except OSError as e2:
                self._broken = e2.strerror or str(e2)
            raise SessionFileError(self.name, f"cannot write the journal ({e.strerror or e})") from e
        self._end += len(data)


def _next_payload(f, left: int) -> bytes | None:
    """The next record's payload, or None where the file ends or the record is torn or damaged."""
    head = f.read(_HEAD.size)
    if len(head) < _HEAD.size:
        return None
    n, digest = _HEAD.unpack(head)
    if n > left - _HEAD.size:
        return None
    payload = f.read(n)
    return payload if len(payload) == n and hashlib.sha256(payload).digest() == digest else None


def _open_journal(path, name: str):
    try:
        return open(path, "rb")  # noqa: SIM115 (closed by the caller)
    except FileNotFoundError:
        raise SessionFileNotFoundError(name) from None
    except IsADirectoryError:
        raise SessionFileError(name, "is a folder, not a journal file") from None
    except OSError as e:
        raise SessionFileError(name, f"cannot read the journal ({e.strerror or e})") from e


def _read_header(f, size: int, name: str) -> dict:
    magic = f.read(8)
    if magic != JOURNAL_MAGIC:
        if not magic:
            raise SessionFileError(name, "the file is empty, not a journal")
        if magic == MAGIC:
            raise SessionFileError(name, "is a session file, not a journal (use load_session)")
        if len(magic) < 8 and JOURNAL_MAGIC.startswith(magic):
            raise SessionFileError(name, "truncated: the journal ends inside its signature")
        raise SessionFileError(name, f"not a hairsketch journal (it does not start with {JOURNAL_MAGIC!r})")
    payload = _next_payload(f, size - 8)
    if payload is None:
        raise SessionFileError(name, "the journal header is truncated or damaged")
    (header,) = unpack_all(memoryview(payload), name, ("journal header",))
    if not isinstance(header, dict) or header.get("format") != JOURNAL_FORMAT:
        raise SessionFileError(name, f"the journal header does not name the format {JOURNAL_FORMAT!r}")
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise SessionFileError(name, f"the journal's version must be a positive int, got {version!r}")
    if version > JOURNAL_VERSION:
        problem = f"journal version {version} is newer than this hairsketch reads ({JOURNAL_VERSION})"
        raise SessionFileError(name, f"{problem}; update hairsketch")
    meta = header.get("meta")
    if not isinstance(meta, dict) or set(header) != {"format", "version", "meta"}:
        raise SessionFileError(name, "the journal header must hold exactly format, version and a meta dict")
    _hash_of(meta, name, "meta")  # checks the types
    return meta


def _apply(record, ops: list, cursor: int, name: str) -> int:
    """Apply one decoded record to ``ops`` in place; the new cursor. SessionFileError if it is invalid."""
    kind = record.get("type") if isinstance(record, dict) else None
    if kind == "append" and set(record) == {"type", "at", "op"}:
        check_cursor(record["at"], len(ops), name)
        op = record["op"]
        _check_op(op, "op", name)
        _hash_of(op, name, "op")  # checks the types
        if record["at"] >= MAX_OPERATIONS:
            raise SessionFileError(name, f"over {MAX_OPERATIONS} operations")
        ops[record["at"] :] = [op]
        return len(ops)
    if kind == "cursor" and set(record) == {"type", "cursor"}:
        check_cursor(record["cursor"], len(ops), name)
        return record["cursor"]
    raise SessionFileError(name, "not a journal record")


def recover_journal(path, *, return_dropped: bool = False):
    """The document rebuilt from every complete record of the journal at ``path``.

    A torn or damaged tail (a crash mid-append, garbage) is ignored: recovery
    stops at the first record that is incomplete, fails its hash or does not
    decode. A missing or damaged signature or header is a SessionFileError.
    With ``return_dropped``, returns ``(doc, n)`` with ``n`` the bytes ignored.
    """
    name = os.fsdecode(path)
    with _open_journal(path, name) as f:
        size = os.fstat(f.fileno()).st_size
        meta = _read_header(f, size, name)
        ops: list[dict] = []
        cursor, good = 0, f.tell()
        while (payload := _next_payload(f, size - f.tell())) is not None:
            try:
                (record,) = unpack_all(memoryview(payload), name, ("record",))
                cursor = _apply(record, ops, cursor, name)
            except SessionFileError:
                break
            good = f.tell()
    doc = {"meta": meta, "cursor": cursor, "operations": ops}
    return (doc, size - good) if return_dropped else doc
