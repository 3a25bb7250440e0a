"""The ``.hairsession`` file: a session document as msgpack, byte layout in docs/SESSION_FORMAT.md.

A document is plain data::

    {"meta": {str: plain}, "cursor": int, "operations": [{"kind": str, "params": plain, "outputs": plain}]}

where *plain* is, recursively, None, bool, int (int64), float, str, bytes, list
(tuples write as lists), dict with str keys, or a numpy array of dtype bool,
uint8, int32, int64, float16, float32 or float64. Arrays are stored
little-endian, C order, compressed; they read back as read-only arrays (a
session's history does not change under it). Every problem raises
:class:`SessionFileError` as ``"{file}: {problem}"``; nothing is ever pickled.
"""

from __future__ import annotations

import hashlib
import math
import os
import struct
import zlib
from collections.abc import Callable

import msgpack
import numpy as np

from hairsketch.fileio import PathError
from hairsketch.limits import LIMITS, limit, over

__all__ = [
    "FORMAT",
    "VERSION",
    "MAGIC",
    "MAX_ARRAY_BYTES",
    "MAX_TOTAL_BYTES",
    "MAX_OPERATIONS",
    "MAX_DEPTH",
    "MAX_NDIM",
    "ZLIB_LEVEL",
    "MIGRATIONS",
    "SessionFileError",
    "SessionFileNotFoundError",
    "encode_session",
    "decode_session",
    "save_session",
    "load_session",
    "operation_hash",
]

FORMAT = "hairsketch.session"
VERSION = 1
MAGIC = b"HAIRSESS"
MAX_ARRAY_BYTES = 512 * 2**20  #: decoded bytes of one array, str or bytes value
MAX_TOTAL_BYTES = 2 * 2**30  #: decoded bytes of all arrays, str and bytes values of one file
MAX_OPERATIONS = 100_000
MAX_DEPTH = 32  #: nested lists/dicts inside one meta, params or outputs value
MAX_NDIM = 32
ZLIB_LEVEL = 1  #: fast: float data gains little from higher levels
EXT_NDARRAY = 1  #: the msgpack extension type code of an array

#: version N -> function upgrading a decoded version-N body to version N + 1.
MIGRATIONS: dict[int, Callable[[dict], dict]] = {}

RAW, ZLIB, SHUFFLE_ZLIB = 0, 1, 2
_DTYPES = ("|b1", "|u1", "<i4", "<i8", "<f2", "<f4", "<f8")  # code = index + 1
_CODE_OF = {np.dtype(s): i + 1 for i, s in enumerate(_DTYPES)}
_ALLOWED = "bool, uint8, int32, int64, float16, float32, float64"
_INT64 = (-(2**63), 2**63 - 1)
_OP_KEYS = ("kind", "params", "outputs")


class SessionFileError(PathError):
    """A session or journal file that cannot be read or written; ``str(err)`` is ``"{path}: {problem}"``
    (``file`` is the same as ``path``)."""

    @property
    def file(self) -> str:
        return self.path


class SessionFileNotFoundError(SessionFileError, FileNotFoundError):
    """A session or journal file that does not exist; also a ``FileNotFoundError``."""

    def __init__(self, file, problem: str = "no such file"):
        SessionFileError.__init__(self, file, problem)


def _fail(where: str, problem: str) -> str:
    return f"{where}: {problem}" if where else problem


def _key_path(path: str, key: str) -> str:
    return f"{path}.{key}" if key.isidentifier() else f"{path}[{key!r}]"


def _type_name(x) -> str:
    t = type(x)
    return t.__name__ if t.__module__ == "builtins" else f"{t.__module__}.{t.__qualname__}"


# ---------------------------------------------------------------- writing


def _ext_header(n: int) -> bytes:
    """The msgpack header of an extension value of type EXT_NDARRAY with an n-byte payload."""
    fixed = {1: 0xD4, 2: 0xD5, 4: 0xD6, 8: 0xD7, 16: 0xD8}
    if n in fixed:
        return bytes((fixed[n], EXT_NDARRAY))
    if n < 2**8:
        return struct.pack(">BBb", 0xC7, n, EXT_NDARRAY)
    if n < 2**16:
        return struct.pack(">BHb", 0xC8, n, EXT_NDARRAY)
    return struct.pack(">BIb", 0xC9, n, EXT_NDARRAY)


class _Emitter:
    """Checks plain data and writes it as msgpack chunks to ``write``.

    ``canonical``: dict keys sorted and arrays uncompressed (the hashed form).
    ``total`` counts decoded bytes (arrays, str, bytes) against MAX_TOTAL_BYTES.
    """

    def __init__(self, write, name: str, *, canonical: bool, level: int = ZLIB_LEVEL):
        self.write, self.name, self.canonical, self.level = write, name, canonical, level
        self.pack = msgpack.Packer(autoreset=True, use_bin_type=True).pack
        self.headers = msgpack.Packer(autoreset=True)
        self.total = 0

    def error(self, path: str, problem: str) -> SessionFileError:
        return SessionFileError(self.name, _fail(path, problem))

    def count(self, n: int, path: str) -> None:
        if n > MAX_ARRAY_BYTES:
            raise self.error(path, f"{n} bytes, over the limit of {MAX_ARRAY_BYTES} bytes per value")
        self.total += n
        if self.total > MAX_TOTAL_BYTES:
            raise self.error(path, f"the document holds over {MAX_TOTAL_BYTES} bytes of data (the limit)")

    def key(self, k, path: str = "") -> None:
        """A dict key or a field name of the layout (not counted towards MAX_TOTAL_BYTES)."""
        if not isinstance(k, str):
            raise self.error(path, f"dict key {k!r} is a {_type_name(k)}, not a str")
        try:
            self.write(self.pack(str(k)))
        except UnicodeEncodeError:
            raise self.error(path, f"dict key {k!r} is not valid Unicode (lone surrogate)") from None

    def value(self, x, path: str, depth: int = 0) -> None:
        if x is None or isinstance(x, bool):
            self.write(self.pack(x))
        elif isinstance(x, int):
            if not _INT64[0] <= x <= _INT64[1]:
                raise self.error(path, f"integer {x} does not fit in int64")
            self.write(self.pack(int(x)))
        elif isinstance(x, float):
            self.write(self.pack(float(x)))
        elif isinstance(x, str):
            try:
                b = x.encode("utf-8")
            except UnicodeEncodeError:
                raise self.error(path, "string is not valid Unicode (lone surrogate)") from None
            self.count(len(b), path)
            self.write(self.pack(str(x)))
        elif isinstance(x, (bytes, bytearray)):
            self.count(len(x), path)
            self.write(self.pack(bytes(x)))
        elif isinstance(x, np.ndarray):
            self.array(x, path)
        elif isinstance(x, (list, tuple, dict)):
            if depth >= MAX_DEPTH:
                raise self.error(path, f"nested deeper than {MAX_DEPTH} lists or dicts")
            if isinstance(x, dict):
                self.write(self.headers.pack_map_header(len(x)))
                for k in sorted(x) if self.canonical and _all_str(x) else x:
                    self.key(k, path)
                    self.value(x[k], _key_path(path, k), depth + 1)
            else:
                self.write(self.headers.pack_array_header(len(x)))
                for i, v in enumerate(x):
                    self.value(v, f"{path}[{i}]", depth + 1)
        else:
            hint = " (convert numpy scalars with int(), float(), bool())" if isinstance(x, np.generic) else ""
            raise self.error(path, f"unsupported type {_type_name(x)}{hint}")

    def array(self, a: np.ndarray, path: str) -> None:
        code = _CODE_OF.get(a.dtype.newbyteorder("<")) if a.dtype.fields is None else None
        if code is None:
            raise self.error(path, f"array dtype {a.dtype} is not allowed (allowed: {_ALLOWED})")
        if a.ndim > MAX_NDIM:
            raise self.error(path, f"array has {a.ndim} dimensions, over the limit of {MAX_NDIM}")
        a = np.array(a, dtype=_DTYPES[code - 1], order="C", copy=None)  # ascontiguousarray makes 0-d 1-d
        self.count(a.nbytes, path)
        raw = a.reshape(-1).view(np.uint8)
        codec, data = RAW, memoryview(raw)
        if not self.canonical and self.level > 0 and a.nbytes > 0:
            # float byte planes hold runs and few long matches: Z_RLE is faster and nearly as small
            if a.dtype.kind == "f":
                z = zlib.compressobj(self.level, zlib.DEFLATED, 15, 8, zlib.Z_RLE)
                packed, codec = z.compress(raw.reshape(-1, a.itemsize).T.tobytes()) + z.flush(), SHUFFLE_ZLIB
            else:
                packed, codec = zlib.compress(raw, self.level), ZLIB
            if len(packed) < a.nbytes:
                data = packed
            else:
                codec = RAW
        head = struct.pack(f"<BBB5x{a.ndim}Q", codec, code, a.ndim, *a.shape)
        self.write(_ext_header(len(head) + len(data)))
        self.write(head)
        self.write(data)


def _all_str(d: dict) -> bool:
    return all(isinstance(k, str) for k in d)


def _check_op(op, where: str, name: str) -> None:
    if not isinstance(op, dict):
        raise SessionFileError(name, f"{where}: an operation must be a dict, got {_type_name(op)}")
    keys = set(op)
    if keys != set(_OP_KEYS):
        extra, missing = sorted(map(str, keys - set(_OP_KEYS))), sorted(set(_OP_KEYS) - keys)
        what = f"unexpected key {extra[0]!r}" if extra else f"missing {missing[0]!r}"
        raise SessionFileError(name, f"{where}: {what} (an operation has exactly kind, params, outputs)")
    if not isinstance(op["kind"], str) or not op["kind"]:
        raise SessionFileError(name, f"{where}.kind: must be a non-empty str, got {op['kind']!r}")


def _op(op: dict) -> dict:
    return {k: op[k] for k in _OP_KEYS}


def _hash_of(value, name: str, path: str = "", e: _Emitter | None = None) -> str:
    """Hex sha256 of the canonical msgpack of ``value``; ``e`` shares its byte count across calls."""
    h = hashlib.sha256()
    e = e or _Emitter(None, name, canonical=True)
    e.write = h.update
    e.value(value, path, -1)  # depth -1: the wrapping dict does not count towards MAX_DEPTH
    return h.hexdigest()


def operation_hash(op: dict, *, name: str = "operation") -> str:
    """Hex sha256 of the canonical msgpack of ``{"kind", "params", "outputs"}`` (docs/SESSION_FORMAT.md).

    Independent of compression and of dict key order; arrays count by dtype,
    shape and little-endian bytes.
    """
    _check_op(op, "operation", name)
    return _hash_of(_op(op), name, "operation")


def _document_hash(meta: dict, cursor: int, hashes: list[str], name: str) -> str:
    return _hash_of({"cursor": cursor, "meta": meta, "operations": hashes}, name)


def _check_document(doc, name: str) -> None:
    if not isinstance(doc, dict):
        raise SessionFileError(name, f"a session document must be a dict, got {_type_name(doc)}")
    for key in ("meta", "cursor", "operations"):
        if key not in doc:
            raise SessionFileError(name, f"the document has no {key!r}")
    extra = sorted(map(str, set(doc) - {"meta", "cursor", "operations"}))
    if extra:
        raise SessionFileError(name, f"unexpected key {extra[0]!r} in the document")
    if not isinstance(doc["meta"], dict):
        raise SessionFileError(name, f"meta: must be a dict, got {_type_name(doc['meta'])}")
    ops = doc["operations"]
    if not isinstance(ops, (list, tuple)):
        raise SessionFileError(name, f"operations: must be a list, got {_type_name(ops)}")
    if len(ops) > MAX_OPERATIONS:
        raise SessionFileError(name, f"{len(ops)} operations, over the limit of {MAX_OPERATIONS}")
    check_cursor(doc["cursor"], len(ops), name)
    for i, op in enumerate(ops):
        _check_op(op, f"operations[{i}]", name)


def check_cursor(cursor, n: int, name: str) -> None:
    """Refuse a cursor that is not an int in 0..n."""
    if not isinstance(cursor, int) or isinstance(cursor, bool):
        raise SessionFileError(name, f"cursor: must be an int, got {_type_name(cursor)}")
    if not 0 <= cursor <= n:
        raise SessionFileError(name, f"cursor {cursor} is out of range 0..{n}")


def _emit_session(doc, write, name: str, level: int) -> None:
    _check_document(doc, name)
    meta, cursor, ops = doc["meta"], doc["cursor"], doc["operations"]
    hasher = _Emitter(None, name, canonical=True)
    hashes = [_hash_of(_op(op), name, f"operations[{i}]", hasher) for i, op in enumerate(ops)]
    e = _Emitter(write, name, canonical=False, level=level)
    write(MAGIC)
    write(e.headers.pack_map_header(2))
    for k, v in (("format", FORMAT), ("version", VERSION)):
        e.key(k)
        e.write(e.pack(v))
    write(e.headers.pack_map_header(4))
    e.key("meta")
    e.value(meta, "meta")
    e.key("cursor")
    e.value(cursor, "cursor")
    e.key("operations")
    write(e.headers.pack_array_header(len(ops)))
    for i, (op, h) in enumerate(zip(ops, hashes, strict=True)):
        write(e.headers.pack_map_header(4))
        for k in _OP_KEYS:
            e.key(k)
            e.value(op[k], f"operations[{i}].{k}")
        e.key("hash")
        e.key(h)
    e.key("hash")
    e.key(_document_hash(meta, cursor, hashes, name))


def encode_session(doc: dict, *, source: str = "session", level: int = ZLIB_LEVEL) -> bytes:
    """The bytes of a ``.hairsession`` file holding ``doc``; ``level`` is the zlib level (0: store)."""
    chunks: list = []
    _emit_session(doc, chunks.append, source, level)
    return b"".join(chunks)


def save_session(path, doc: dict, *, level: int = ZLIB_LEVEL) -> None:
    """Write ``doc`` to ``path`` atomically: a kill mid-save leaves the previous file intact."""
    from hairsketch.fileio import OutputFileError, atomic_write

    chunks: list = []
    _emit_session(doc, chunks.append, os.fsdecode(path), level)  # every check before the file is touched
    try:
        atomic_write(path, lambda f: [f.write(c) for c in chunks])
    except OutputFileError as e:
        raise SessionFileError(path, e.problem) from None


# ---------------------------------------------------------------- reading


def read_bytes(path, what: str, magic: bytes | None = None) -> bytes:
    """The whole file, size and (with ``magic``) signature checked before the rest is read; a
    missing file, a folder, an unreadable or over-budget file is a :class:`SessionFileError`."""
    from hairsketch.limits import read_input

    def error(p, problem):
        return SessionFileNotFoundError(p) if problem == "no such file" else SessionFileError(p, problem)

    if magic is None:
        return read_input(path, error, what)
    try:
        return read_input(path, error, what, magic=magic)
    except SessionFileError as e:
        if "signature" not in e.problem:
            raise
    with open(path, "rb") as f:  # only the head: the decoder says what the file is instead
        return f.read(len(magic))


def _inflate(data: memoryview, n: int, name: str) -> bytes:
    """Exactly ``n`` bytes from a zlib stream, never allocating more than ``n + 1``."""
    d = zlib.decompressobj()
    try:
        out = d.decompress(data, max(n, 1))  # max_length 0 would mean "no limit"
        if len(out) == n and not d.eof and d.decompress(d.unconsumed_tail, 1):
            out += b"?"
    except zlib.error as e:
        raise SessionFileError(name, f"array data is not a valid zlib stream ({e})") from None
    if len(out) > n:
        raise SessionFileError(name, f"array data inflates to more than the {n} bytes its shape needs")
    if not d.eof:
        raise SessionFileError(name, "array data ends inside its zlib stream")
    if len(out) < n:
        raise SessionFileError(name, f"array data inflates to {len(out)} bytes, its shape needs {n}")
    if d.unused_data:
        raise SessionFileError(name, f"{len(d.unused_data)} bytes after an array's zlib stream")
    return out


def _read_array(p: bytes, name: str, budget: list[int]) -> np.ndarray:  # budget: [left, total]
    """Decode an EXT_NDARRAY payload, checking the declared size before inflating anything."""
    if len(p) < 8:
        raise SessionFileError(name, "array header is truncated")
    codec, code, ndim = p[0], p[1], p[2]
    if any(p[3:8]):
        raise SessionFileError(name, "array header has non-zero reserved bytes")
    if not 1 <= code <= len(_DTYPES):
        raise SessionFileError(name, f"array dtype code {code} is not allowed (1..7: {_ALLOWED})")
    if codec > SHUFFLE_ZLIB:
        raise SessionFileError(name, f"unknown array codec {codec}")
    if ndim > MAX_NDIM or len(p) < 8 + 8 * ndim:
        raise SessionFileError(name, f"array header is truncated or has {ndim} dims (at most {MAX_NDIM})")
    shape = struct.unpack_from(f"<{ndim}Q", p, 8)
    dtype = np.dtype(_DTYPES[code - 1])
    nbytes = dtype.itemsize * math.prod(shape)
    if nbytes > MAX_ARRAY_BYTES:
        what = f"array of shape {list(shape)} {dtype.name}"
        raise SessionFileError(name, f"{what} is {nbytes} bytes, over the limit of {MAX_ARRAY_BYTES}")
    if nbytes > limit("array_bytes"):
        what = f"an array of shape {list(shape)} {dtype.name} has"
        raise SessionFileError(name, over("array_bytes", nbytes, what))
    budget[0] -= nbytes
    if budget[0] < 0:
        if budget[1] < MAX_TOTAL_BYTES:
            raise SessionFileError(
                name, over("session_bytes", budget[1] - budget[0], "the arrays hold at least")
            )
        raise SessionFileError(name, f"the arrays hold over {MAX_TOTAL_BYTES} bytes in all (the limit)")
    data = memoryview(p)[8 + 8 * ndim :]
    if codec == RAW:
        if len(data) != nbytes:
            raise SessionFileError(
                name, f"array data is {len(data)} bytes, its shape {list(shape)} {dtype.name} needs {nbytes}"
            )
        buf = data
    else:
        buf = _inflate(data, nbytes, name)
        if codec == SHUFFLE_ZLIB:
            buf = np.frombuffer(buf, np.uint8).reshape(dtype.itemsize, -1).T.tobytes()
    try:
        a = np.frombuffer(buf, dtype).reshape(shape)
    except ValueError:
        raise SessionFileError(name, f"array shape {list(shape)} is invalid") from None
    if dtype.kind == "b" and np.frombuffer(buf, np.uint8).max(initial=0) > 1:
        raise SessionFileError(name, "a bool array holds bytes other than 0 and 1")
    a.flags.writeable = False
    return a


def unpack_all(data: memoryview, name: str, parts: tuple[str, ...]) -> list:
    """The msgpack objects named ``parts`` that make up ``data`` exactly, with every size limited."""
    total = min(MAX_TOTAL_BYTES, limit("session_bytes"))
    budget = [total, total]

    def hook(code: int, payload: bytes):
        if code != EXT_NDARRAY:
            raise SessionFileError(name, f"unknown msgpack extension type {code}")
        return _read_array(payload, name, budget)

    n = len(data)
    cap = limit("objects")
    count = [0]

    def counted(x):  # each container, when built: its items count towards the objects limit
        count[0] += len(x) + 1
        if count[0] > cap:
            raise SessionFileError(name, over("objects", count[0], "the data holds more than"))
        return x

    u = msgpack.Unpacker(
        raw=False,
        strict_map_key=True,
        ext_hook=hook,
        list_hook=counted,
        object_hook=counted,
        max_buffer_size=max(n, 1),
        max_str_len=min(n, MAX_ARRAY_BYTES),
        max_bin_len=min(n, MAX_ARRAY_BYTES),
        max_ext_len=min(n, MAX_ARRAY_BYTES + 8 + 8 * MAX_NDIM),
        max_array_len=min(n, cap),
        max_map_len=min(n // 2, cap),
    )
    u.feed(data)
    out = []
    for part in parts:
        try:
            out.append(u.unpack())
        except SessionFileError:
            raise
        except msgpack.OutOfData:
            raise SessionFileError(name, f"truncated: the data ends inside the {part}") from None
        except msgpack.StackError:
            raise SessionFileError(name, f"the {part} is nested too deeply") from None
        except (ValueError, TypeError, msgpack.UnpackException) as e:
            text = str(e)
            if "exceeds max_array_len" in text or "exceeds max_map_len" in text:
                if len(data) // 2 > cap:  # the container is larger than the objects limit allows
                    raise SessionFileError(
                        name,
                        f"the {part} holds a list or map over the limit of {cap:,} "
                        f"items (raise it with {LIMITS['objects'].env})",
                    ) from None
            how = "truncated or damaged" if "exceeds max_" in text else "damaged"
            detail = f" ({text})" if text.strip() else f" ({type(e).__name__})"
            raise SessionFileError(name, f"the {part} is {how}{detail}") from None
    if u.tell() != n:
        raise SessionFileError(name, f"{n - u.tell()} bytes of trailing data after the {parts[-1]}")
    return out


def decode_session(data: bytes, source: str = "session") -> dict:
    """The document in ``.hairsession`` bytes; ``source`` names the file in error messages."""
    name = source
    view = memoryview(data).cast("B")
    if len(view) == 0:
        raise SessionFileError(name, "the file is empty, not a session")
    if bytes(view[:8]) != MAGIC:
        if len(view) < 8 and MAGIC.startswith(bytes(view)):
            raise SessionFileError(name, "truncated: the file ends inside the signature")
        if bytes(view[:8]) == b"HAIRJRNL":
            raise SessionFileError(name, "is a hairsketch journal, not a session file (use recover_journal)")
        from hairsketch.limits import sniff

        found = sniff(bytes(view[:8]))
        why = f"it is {found}" if found else f"it does not start with {MAGIC!r}"
        raise SessionFileError(name, f"not a hairsketch session file ({why})")
    header, body = unpack_all(view[8:], name, ("header", "body"))
    version = _check_header(header, name)
    for v in range(version, VERSION):
        if v not in MIGRATIONS:
            raise SessionFileError(name, f"version {v} is no longer readable (no migration to {v + 1})")
        try:
            body = MIGRATIONS[v](body)
        except SessionFileError:
            raise
        except Exception as e:
            raise SessionFileError(name, f"cannot upgrade from version {v} to {v + 1} ({e!r})") from e
    return _check_body(body, name, verify=version == VERSION)


def _check_header(header, name: str) -> int:
    if not isinstance(header, dict) or "format" not in header:
        raise SessionFileError(name, "the header is not a map with a 'format'")
    if header["format"] != FORMAT:
        raise SessionFileError(name, f"unknown format {header['format']!r} (expected {FORMAT!r})")
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise SessionFileError(name, f"the header's version must be a non-negative int, got {version!r}")
    if version > VERSION:
        problem = f"session file version {version} is newer than this hairsketch reads ({VERSION})"
        raise SessionFileError(name, f"{problem}; update hairsketch")
    for key in sorted(map(str, set(header) - {"format", "version"})):
        raise SessionFileError(name, f"unexpected key {key!r} in the header")
    return version


def _check_body(body, name: str, *, verify: bool) -> dict:
    """The document in a decoded body; ``verify``: check the stored hashes (a migrated body has none)."""
    if not isinstance(body, dict):
        raise SessionFileError(name, f"the body must be a map, got {_type_name(body)}")
    keys = {"meta", "cursor", "operations"}
    for key in sorted(keys - set(body)):
        raise SessionFileError(name, f"the session has no {key!r}")
    for key in sorted(map(str, set(body) - keys - {"hash"})):
        raise SessionFileError(name, f"unexpected key {key!r} in the session")
    meta, cursor, ops = body["meta"], body["cursor"], body["operations"]
    if not isinstance(meta, dict):
        raise SessionFileError(name, f"meta: must be a dict, got {_type_name(meta)}")
    if not isinstance(ops, list):
        raise SessionFileError(name, f"operations: must be a list, got {_type_name(ops)}")
    if len(ops) > MAX_OPERATIONS:
        raise SessionFileError(name, f"{len(ops)} operations, over the limit of {MAX_OPERATIONS}")
    hasher = _Emitter(None, name, canonical=True)
    _hash_of(meta, name, "meta", hasher)  # checks the types
    out, hashes = [], []
    for i, op in enumerate(ops):
        stored = op.pop("hash", None) if isinstance(op, dict) else None
        _check_op(op, f"operations[{i}]", name)
        h = _hash_of(op, name, f"operations[{i}]", hasher)
        if verify and stored != h:
            raise SessionFileError(name, f"operation {i} ({op['kind']!r}) is damaged: its hash differs")
        out.append(_op(op))
        hashes.append(h)
    check_cursor(cursor, len(ops), name)
    if verify and body.get("hash") != _document_hash(meta, cursor, hashes, name):
        raise SessionFileError(name, "the session's hash does not match its meta, cursor or operations")
    return {"meta": meta, "cursor": cursor, "operations": out}


def load_session(path) -> dict:
    """The document in the ``.hairsession`` file at ``path``."""
    return decode_session(read_bytes(path, "session", MAGIC), os.fsdecode(path))


def __getattr__(name: str):
    """``Journal`` and ``recover_journal`` live in ``journal.py``; importable from here too."""
    if name in ("Journal", "recover_journal"):
        from hairsketch.session import journal

        return getattr(journal, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
