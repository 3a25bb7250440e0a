"""Read a torch weights file (``.pt``) into numpy arrays, without torch.

``torch.save`` writes a zip archive: ``<root>/data.pkl`` (a pickle of the state
dict whose tensors refer to storages by key), ``<root>/data/<key>`` (each
storage's raw little-endian bytes) and ``<root>/byteorder``. The pickle is read
by a *restricted* unpickler that knows only what a state dict of tensors holds:
``torch._utils._rebuild_tensor_v2``, the typed storage classes
(``torch.HalfStorage``, ``torch.FloatStorage``, ...) and
``collections.OrderedDict``, each mapped to a numpy builder. Any other global
(the way a pickle runs code) is refused, so reading a file never runs code
from it, and nothing of torch is imported.

Errors are :class:`~hairsketch.models.config.WeightsError` one-liners naming the
file, as :func:`hairsketch.models.s2onet.load_weights` gives.
"""

from __future__ import annotations

import collections
import io
import os
import pickle
import pickletools
import zipfile

import numpy as np

from hairsketch.models.config import WeightsError

__all__ = ["read_state_dict"]

#: torch's typed storages that numpy can hold (bfloat16 has no numpy dtype).
_STORAGES = {
    "HalfStorage": np.float16,
    "FloatStorage": np.float32,
    "DoubleStorage": np.float64,
    "LongStorage": np.int64,
    "IntStorage": np.int32,
    "ShortStorage": np.int16,
    "CharStorage": np.int8,
    "ByteStorage": np.uint8,
    "BoolStorage": np.bool_,
}


#: The pickle opcodes a state dict of tensors needs (torch.save's protocol 2, and 4's framing);
#: checked before unpickling, with every memo index below the opcode count, so that a damaged
#: file cannot make the unpickler allocate gigabytes (a memo put at index 10^9).
_OPCODES = frozenset(
    "PROTO FRAME STOP MARK EMPTY_DICT EMPTY_TUPLE EMPTY_LIST TUPLE TUPLE1 TUPLE2 TUPLE3 LIST DICT "
    "APPEND APPENDS SETITEM SETITEMS BINPUT LONG_BINPUT MEMOIZE BINGET LONG_BINGET BININT BININT1 "
    "BININT2 LONG1 BINFLOAT NEWTRUE NEWFALSE NONE BINUNICODE SHORT_BINUNICODE GLOBAL STACK_GLOBAL "
    "REDUCE BUILD BINPERSID".split()
)


def _check_opcodes(data: bytes) -> None:
    """Refuse (ValueError, _Refused) a pickle with an opcode outside :data:`_OPCODES` or a
    memo index past its opcode count; the pickle is parsed, never run."""
    ops = list(pickletools.genops(data))
    for op, arg, _ in ops:
        if op.name not in _OPCODES:
            raise _Refused(f"the pickle opcode {op.name}")
        if op.name in ("BINPUT", "LONG_BINPUT", "BINGET", "LONG_BINGET") and not 0 <= arg < len(ops):
            raise ValueError(f"memo index {arg} in a pickle of {len(ops)} opcodes")


class _Refused(Exception):
    """Something in the pickle that a state dict of tensors never holds."""


class _NotState(Exception):
    """The pickle holds something other than a dict of tensors."""


class _TooBig(Exception):
    """A member inflates past ``HAIRSKETCH_MAX_ARRAY_BYTES``: refused before it is read."""


def _read(archive: zipfile.ZipFile, name: str) -> bytes:
    """Member ``name`` (KeyError when missing), refused by its size in the zip directory before it
    inflates when over the array limit (a small file may declare gigabytes)."""
    from hairsketch.limits import limit, over

    size = archive.getinfo(name).file_size
    if size > limit("array_bytes"):
        raise _TooBig(over("array_bytes", size, f"member {name} inflates to"))
    return archive.read(name)


class _Storage:
    """A storage class named in the pickle (its dtype only)."""

    def __init__(self, dtype):
        self.dtype = np.dtype(dtype)


def _rebuild_tensor_v2(storage, offset, size, stride, requires_grad=False, hooks=None, metadata=None):
    """``torch._utils._rebuild_tensor_v2``: a strided view of ``storage`` (1-D array), copied."""
    if not isinstance(storage, np.ndarray):
        raise ValueError("a tensor without a storage")
    size, stride = tuple(int(s) for s in size), tuple(int(s) for s in stride)
    if len(size) != len(stride) or min((*size, 0)) < 0 or min((*stride, 0)) < 0 or int(offset) < 0:
        raise ValueError(f"a tensor of size {size} and stride {stride}")
    last = int(offset) + sum((n - 1) * s for n, s in zip(size, stride, strict=True)) if all(size) else 0
    if (all(size) and last >= storage.size) or int(np.prod(size, dtype=np.float64)) > storage.size:
        raise ValueError(f"a tensor of size {size} beyond its storage ({storage.size} elements)")
    item = storage.itemsize
    view = np.lib.stride_tricks.as_strided(
        storage[int(offset) :], size, tuple(s * item for s in stride), writeable=False
    )
    return np.array(view)


class _Unpickler(pickle.Unpickler):
    """Maps torch's tensor and storage globals to numpy builders; refuses every other global."""

    def __init__(self, data: bytes, archive: zipfile.ZipFile, root: str):
        super().__init__(io.BytesIO(data))
        self.archive, self.root = archive, root

    def find_class(self, module: str, name: str):
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return _rebuild_tensor_v2
        if module == "torch" and name in _STORAGES:
            return _Storage(_STORAGES[name])
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        raise _Refused(f"the global {module}.{name}")

    def persistent_load(self, pid):
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"):
            raise _Refused(f"the persistent id {str(pid)[:60]}")
        _, kind, key, _location, numel = pid
        if not isinstance(kind, _Storage) or not isinstance(key, str) or not isinstance(numel, int):
            raise _Refused(f"the storage {str(pid)[:60]}")
        try:
            raw = _read(self.archive, f"{self.root}/data/{key}")
        except KeyError:
            raise ValueError(f"storage {key!r} missing from the archive") from None
        if len(raw) != numel * kind.dtype.itemsize:
            raise ValueError(f"storage {key!r} has {len(raw)} bytes, not {numel} {kind.dtype} values")
        return np.frombuffer(raw, kind.dtype.newbyteorder("<"))


def check_sizes(path: str | os.PathLike) -> None:
    """Refuse a weights file over ``HAIRSKETCH_MAX_FILE_BYTES``, or one whose zip directory
    declares a member inflating past ``HAIRSKETCH_MAX_ARRAY_BYTES``, before anything is read
    (torch's loader as well as this one): :class:`WeightsError` naming the file and the limit.
    A file that is not a zip passes (the readers say what it is)."""
    from hairsketch.limits import limit, over

    path = os.fspath(path)
    if os.path.getsize(path) > limit("file_bytes"):
        raise WeightsError(f"{path}: {over('file_bytes', os.path.getsize(path), 'the file has')}")
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
    except (zipfile.BadZipFile, OSError):
        return
    for info in members:
        if info.file_size > limit("array_bytes"):
            raise WeightsError(
                f"{path}: {over('array_bytes', info.file_size, f'member {info.filename} inflates to')}"
            )


def read_state_dict(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The state dict of a ``torch.save`` file as float32 numpy arrays, keyed as torch keys it.

    Raises :class:`WeightsError` naming the file when it is missing, not a zip, truncated,
    over ``HAIRSKETCH_MAX_FILE_BYTES`` or with a member inflating past
    ``HAIRSKETCH_MAX_ARRAY_BYTES`` (refused before reading it), or holds anything but a dict
    of tensors (a foreign pickle global is refused, never run).
    """
    from hairsketch.limits import not_a

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise WeightsError(f"{path}: weights file not found")
    check_sizes(path)
    with open(path, "rb") as f:
        head = f.read(8)
    if not head.startswith(b"PK\x03\x04"):
        raise WeightsError(f"{path}: {not_a('torch weights (.pt)', head, b'PK')}")
    try:
        with zipfile.ZipFile(path) as archive:
            pkl = [n for n in archive.namelist() if n.endswith("/data.pkl") and n.count("/") == 1]
            if len(pkl) != 1:
                raise ValueError("no data.pkl: not a torch.save archive")
            root = pkl[0].split("/")[0]
            order = _read_opt(archive, f"{root}/byteorder")
            if order not in (None, b"little"):
                raise ValueError(f"byte order {order!r}, not little-endian")
            data = _read(archive, pkl[0])
            _check_opcodes(data)
            state = _Unpickler(data, archive, root).load()
        if not isinstance(state, dict) or not all(
            isinstance(k, str) and isinstance(v, np.ndarray) and v.dtype.kind in "fiub"
            for k, v in state.items()
        ):
            raise _NotState()
        return {k: v.astype(np.float32) for k, v in state.items()}
    except _NotState:
        raise WeightsError(f"{path}: not a state dict of tensors") from None
    except _TooBig as exc:
        raise WeightsError(f"{path}: {exc}") from None
    except _Refused as exc:
        raise WeightsError(
            f"{path}: not a readable weights file (it holds {exc}, which is never loaded)"
        ) from None
    except Exception as exc:  # zip, unpickling and rebuild errors of a damaged or hostile file
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise WeightsError(f"{path}: not a readable weights file ({first[:200]})") from None


def _read_opt(archive: zipfile.ZipFile, name: str) -> bytes | None:
    try:
        return _read(archive, name).strip()
    except KeyError:
        return None
