import hashlib
import os
import signal
import struct
import subprocess
import sys
import time
import zlib

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from hairsketch.session import fileformat as ff
from hairsketch.session.fileformat import (
    MAGIC,
    SessionFileError,
    SessionFileNotFoundError,
    decode_session,
    encode_session,
    load_session,
    operation_hash,
    save_session,
)
from hairsketch.session.journal import JOURNAL_MAGIC, Journal, recover_journal

DTYPES = ["|b1", "|u1", "<i4", "<i8", "<f2", "<f4", "<f8"]


def nan_with_payload(bits=0x7FF8_0000_0000_1234):
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


def same(a, b) -> bool:
    """Bit-exact equality: same types, dict key order, array dtype, shape and bytes, float bits."""
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype.str == b.dtype.str
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    return a == b


def small_doc():
    rng = np.random.default_rng(1)
    return {
        "meta": {"app": "hairsketch", "created": 1.5},
        "cursor": 1,
        "operations": [
            {"kind": "view", "params": {"yaw": 90.0, "pitch": 0.0}, "outputs": None},
            {
                "kind": "build",
                "params": {"seed": 3, "tags": ["a", b"\x00\x01"]},
                "outputs": {
                    "noise": rng.random(6, dtype=np.float32),  # incompressible: stored raw
                    "mask": np.arange(40) % 3 == 0,  # zlib
                    "field": np.zeros((3, 2, 2, 2), np.float32),  # shuffle + zlib
                },
            },
        ],
    }


VALID = encode_session(small_doc())


# ---------------------------------------------------------------- an independent reader/writer, per the docs


def canon(x):
    """The canonical form of docs/SESSION_FORMAT.md: keys sorted, arrays as uncompressed ext 1."""
    if isinstance(x, dict):
        return {k: canon(x[k]) for k in sorted(x)}
    if isinstance(x, (list, tuple)):
        return [canon(v) for v in x]
    if isinstance(x, np.ndarray):
        return ext_array(x, codec=0)
    return x


def ext_array(a, codec=0, code=None, shape=None, data=None):
    a = np.ascontiguousarray(a, a.dtype.newbyteorder("<")) if a.ndim else a.astype(a.dtype.newbyteorder("<"))
    code = DTYPES.index(a.dtype.str) + 1 if code is None else code
    shape = a.shape if shape is None else shape
    data = a.tobytes() if data is None else data
    return msgpack.ExtType(1, struct.pack(f"<BBB5x{len(shape)}Q", codec, code, len(shape), *shape) + data)


def sha(x) -> str:
    return hashlib.sha256(msgpack.packb(canon(x), use_bin_type=True)).hexdigest()


def craft(body=None, header=None, *, seal=True):
    """A file built by hand from a body in the document layout; ``seal`` adds the hashes."""
    body = dict(small_doc() if body is None else body)
    if seal and isinstance(body.get("operations"), list):
        hashes = [sha(op) for op in body["operations"]]
        body["operations"] = [{**op, "hash": h} for op, h in zip(body["operations"], hashes, strict=True)]
        body["hash"] = sha({"cursor": body["cursor"], "meta": body["meta"], "operations": hashes})
    header = {"format": "hairsketch.session", "version": 1} if header is None else header

    def default(x):
        if isinstance(x, np.ndarray):
            return ext_array(x)
        raise TypeError(x)

    return MAGIC + msgpack.packb(header) + msgpack.packb(body, use_bin_type=True, default=default)


# ---------------------------------------------------------------- round trips


def test_round_trip_is_bit_exact():
    rng = np.random.default_rng(0)
    outputs = {f"a{d[1:]}": (rng.random((2, 3, 4)) * 200).astype(d) for d in DTYPES}
    nan32 = np.array([0x7FC0_1234, 0xFFC0_0001, 0x0000_0001], np.uint32).view(
        np.float32
    )  # NaN payloads, subnormal
    outputs.update(
        nan32=nan32,
        scalar=np.array(2.5),
        empty=np.zeros((0, 3), np.int64),
        strided=np.arange(20, dtype=np.float64)[::3],
        fortran=np.asfortranarray(rng.random((3, 4)).astype(np.float32)),
    )
    params = {
        "floats": [
            0.1,
            -0.0,
            float("inf"),
            nan_with_payload(),
            nan_with_payload(0x7FF0_0000_0000_0001),
            5e-324,
        ],
        "ints": [0, -1, 2**63 - 1, -(2**63), 127, -33, 2**32],
        "nest": {"a": {"b": [[], {}, [None, True, False]]}},
        "text": "tête 頭 🙂",
        "blob": bytes(range(256)),
        "a key with spaces": 1,
    }
    doc = {
        "meta": {"name": "s", "n": 1},
        "cursor": 2,
        "operations": [{"kind": "k", "params": params, "outputs": outputs}] * 2,
    }
    back = decode_session(encode_session(doc))
    expect = {**doc, "operations": [{"kind": "k", "params": params, "outputs": outputs}] * 2}
    expect["operations"][0]["outputs"]["strided"] = np.ascontiguousarray(outputs["strided"])
    assert same(back, expect)
    arr = back["operations"][0]["outputs"]["af4"]
    assert arr.flags.c_contiguous and not arr.flags.writeable and arr.flags.aligned


def test_tuples_write_as_lists_and_big_endian_as_little():
    doc = {
        "meta": {},
        "cursor": 0,
        "operations": [{"kind": "k", "params": (1, (2, 3)), "outputs": np.arange(3, dtype=">f4")}],
    }
    back = decode_session(encode_session(doc))["operations"][0]
    assert same(back["params"], [1, [2, 3]])
    assert back["outputs"].dtype.str == "<f4" and back["outputs"].tolist() == [0.0, 1.0, 2.0]


def test_save_and_load(tmp_path):
    p = tmp_path / "a.hairsession"
    save_session(p, small_doc())
    assert same(load_session(p), small_doc())
    assert same(load_session(str(p)), small_doc())


plain_leaf = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6)
    | st.binary(max_size=6)
    | hnp.arrays(st.sampled_from(DTYPES), hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=3))
)
plain = st.recursive(
    plain_leaf,
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=4), c, max_size=3),
    max_leaves=10,
)
operation = st.fixed_dictionaries(
    {"kind": st.text(min_size=1, max_size=5), "params": plain, "outputs": plain}
)


@st.composite
def documents(draw):
    ops = draw(st.lists(operation, max_size=3))
    meta = draw(st.dictionaries(st.text(max_size=4), plain, max_size=3))
    return {"meta": meta, "cursor": draw(st.integers(0, len(ops))), "operations": ops}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents(), st.integers(0, 9))
def test_generated_documents_round_trip(doc, level):
    data = encode_session(doc, level=level)
    ops = [{"kind": o["kind"], "params": o["params"], "outputs": o["outputs"]} for o in doc["operations"]]
    assert same(
        decode_session(data), {**doc, "operations": ops}
    )  # operations read back as kind, params, outputs
    assert [operation_hash(op) for op in doc["operations"]] == [sha(op) for op in doc["operations"]]


# ---------------------------------------------------------------- the layout, read by hand


def test_layout_matches_the_documentation():
    data = encode_session(small_doc())
    assert data[:8] == b"HAIRSESS"
    u = msgpack.Unpacker(raw=False, ext_hook=lambda code, p: (code, p))
    u.feed(data[8:])
    header, body = u.unpack(), u.unpack()
    assert header == {"format": "hairsketch.session", "version": 1}
    assert list(body) == ["meta", "cursor", "operations", "hash"] and u.tell() == len(data) - 8
    op = body["operations"][1]
    assert list(op) == ["kind", "params", "outputs", "hash"] and op["hash"] == sha(
        small_doc()["operations"][1]
    )
    codecs = {}
    for key, (code, p) in op["outputs"].items():
        codec, dtype, ndim = p[0], p[1], p[2]
        assert code == 1 and p[3:8] == bytes(5)
        shape = struct.unpack_from(f"<{ndim}Q", p, 8)
        raw = p[8 + 8 * ndim :]
        if codec == 1:
            raw = zlib.decompress(raw)
        elif codec == 2:
            itemsize = np.dtype(DTYPES[dtype - 1]).itemsize
            raw = np.frombuffer(zlib.decompress(raw), np.uint8).reshape(itemsize, -1).T.tobytes()
        assert np.array_equal(
            np.frombuffer(raw, DTYPES[dtype - 1]).reshape(shape), small_doc()["operations"][1]["outputs"][key]
        )
        codecs[key] = codec
    assert codecs == {"noise": 0, "mask": 1, "field": 2}
    hashes = [o["hash"] for o in body["operations"]]
    assert body["hash"] == sha({"cursor": 1, "meta": body["meta"], "operations": hashes})


def test_operation_hash_ignores_key_order_and_compression_not_dtype_or_shape():
    op = {"kind": "k", "params": {"b": 1, "a": 2}, "outputs": np.arange(64, dtype=np.int32) // 8}
    flipped = {"outputs": op["outputs"], "params": {"a": 2, "b": 1}, "kind": "k"}
    assert operation_hash(op) == operation_hash(flipped) == sha(op)
    assert encode_session({"meta": {}, "cursor": 0, "operations": [op]}, level=0) != encode_session(
        {"meta": {}, "cursor": 0, "operations": [op]}, level=9
    )
    assert operation_hash({**op, "outputs": op["outputs"].view(np.float32)}) != operation_hash(op)
    assert operation_hash({**op, "outputs": op["outputs"].reshape(8, 8)}) != operation_hash(op)
    assert operation_hash({**op, "outputs": op["outputs"].astype(">i4")}) == operation_hash(op)
    with pytest.raises(SessionFileError, match=r"operation\.outputs: unsupported type set"):
        operation_hash({**op, "outputs": {1}})


# ---------------------------------------------------------------- refusals on reading


def nested(n):
    """``n`` lists, one inside the other."""
    x = 0
    for _ in range(n):
        x = [x]
    return x


def body_with(**changes):
    return {**small_doc(), **changes}


@pytest.mark.parametrize(
    "data, message",
    [
        (b"", "the file is empty, not a session"),
        (b"HAIR", "truncated: the file ends inside the signature"),
        (b"\x89PNG\r\n\x1a\n" + VALID[8:], "not a hairsketch session file"),
        (JOURNAL_MAGIC + VALID[8:], "is a hairsketch journal, not a session file"),
        (craft(header={"format": "other.thing", "version": 1}), "unknown format 'other.thing'"),
        (
            craft(header={"format": "hairsketch.session", "version": 7}),
            "session file version 7 is newer than this hairsketch reads (1); update hairsketch",
        ),
        (
            craft(header={"format": "hairsketch.session", "version": "1"}),
            "version must be a non-negative int",
        ),
        (craft(header=[1, 2]), "the header is not a map"),
        (
            craft(header={"format": "hairsketch.session", "version": 1, "x": 0}),
            "unexpected key 'x' in the header",
        ),
        (VALID[:-5], "truncated: the data ends inside the body"),
        (VALID[:9], "the header is truncated or damaged (2 exceeds max_map_len(0))"),
        (VALID + b"\x00junk", "5 bytes of trailing data after the body"),
        (craft(body_with(cursor="1")), "cursor: must be an int, got str"),
        (craft(body_with(cursor=True)), "cursor: must be an int, got bool"),
        (craft(body_with(cursor=3)), "cursor 3 is out of range 0..2"),
        (craft(body_with(cursor=-1)), "cursor -1 is out of range 0..2"),
        (craft(body_with(meta=[1])), "meta: must be a dict, got list"),
        (craft(body_with(operations={})), "operations: must be a list, got dict"),
        (craft({"meta": {}, "cursor": 0}, seal=False), "the session has no 'operations'"),
        (craft(body_with(extra=1)), "unexpected key 'extra' in the session"),
        (
            craft(body_with(operations=[{"kind": 3, "params": 0, "outputs": 0}], cursor=0)),
            "operations[0].kind: must be a non-empty str, got 3",
        ),
        (
            craft(body_with(operations=[{"kind": "k", "params": 0}], cursor=0)),
            "operations[0]: missing 'outputs'",
        ),
        (
            craft(body_with(operations=[5], cursor=0), seal=False),
            "operations[0]: an operation must be a dict, got int",
        ),
        (
            craft(body_with(meta={"big": 2**64 - 1})),
            "meta.big: integer 18446744073709551615 does not fit in int64",
        ),
        (craft(body_with(meta={b"k": 1})), "meta: dict key b'k' is a bytes, not a str"),
        (craft(body_with(meta={"d": nested(32)})), "nested deeper than 32 lists or dicts"),
        (
            MAGIC + msgpack.packb({"format": "hairsketch.session", "version": 1}) + b"\x91" * 3000 + b"\x00",
            "the body is nested too deeply",
        ),
        (craft(body_with(meta={"x": msgpack.ExtType(5, b"abc")})), "unknown msgpack extension type 5"),
        (
            craft(body_with(meta={"x": "ok"})).replace(b"\xa2ok", b"\xa2\xff\xfe"),
            "the body is damaged ('utf-8' codec",
        ),
    ],
    ids=lambda x: x if isinstance(x, str) else None,
)
def test_refusals(data, message):
    with pytest.raises(SessionFileError) as e:
        decode_session(data, source="f.hairsession")
    assert str(e.value).startswith("f.hairsession: ") and message in str(e.value)


def meta_array(ext):
    return craft(body_with(meta={"x": ext}))


@pytest.mark.parametrize(
    "ext, message",
    [
        (ext_array(np.zeros(3, np.float32), code=9), "array dtype code 9 is not allowed"),
        (ext_array(np.zeros(3, np.float32), codec=4), "unknown array codec 4"),
        (msgpack.ExtType(1, b"\x00\x06\x01"), "array header is truncated"),
        (
            msgpack.ExtType(1, struct.pack("<BBB5x", 0, 6, 2) + b"\x00" * 8),
            "array header is truncated or has 2 dims",
        ),
        (msgpack.ExtType(1, struct.pack("<BBB5x", 0, 6, 40) + b"\x00" * 320), "has 40 dims (at most 32)"),
        (msgpack.ExtType(1, struct.pack("<BBBBxxxx", 0, 6, 0, 1) + b"\x00" * 4), "non-zero reserved bytes"),
        (
            ext_array(np.zeros(3, np.float32), data=b"\x00" * 8),
            "array data is 8 bytes, its shape [3] float32 needs 12",
        ),
        (
            ext_array(np.zeros(3, np.float32), shape=(2**40, 2**20)),
            "is 4611686018427387904 bytes, over the limit of 536870912",
        ),
        (
            ext_array(np.zeros(3, np.float32), codec=1, data=zlib.compress(b"\x00" * 8)),
            "inflates to 8 bytes, its shape needs 12",
        ),
        (
            ext_array(np.zeros(3, np.float32), codec=1, data=zlib.compress(b"\x00" * 13)),
            "inflates to more than the 12 bytes",
        ),
        (
            ext_array(np.zeros(3, np.float32), codec=1, data=zlib.compress(b"\x00" * 12)[:-3]),
            "ends inside its zlib stream",
        ),
        (
            ext_array(np.zeros(3, np.float32), codec=1, data=zlib.compress(b"\x00" * 12) + b"xy"),
            "2 bytes after an array's zlib stream",
        ),
        (ext_array(np.zeros(3, np.float32), codec=1, data=b"nonsense"), "not a valid zlib stream"),
        (
            ext_array(np.zeros(0, np.float32), codec=1, data=zlib.compress(b"a")),
            "inflates to more than the 0 bytes",
        ),
        (ext_array(np.zeros(3, bool), data=b"\x00\x02\x01"), "a bool array holds bytes other than 0 and 1"),
    ],
    ids=lambda x: x if isinstance(x, str) else None,
)
def test_array_refusals(ext, message):
    with pytest.raises(SessionFileError, match="^f: ") as e:
        decode_session(meta_array(ext), source="f")
    assert message in str(e.value)


def test_hash_mismatch_names_the_operation():
    body = small_doc()
    sealed = craft(body)
    tampered = sealed.replace(msgpack.packb("seed") + b"\x03", msgpack.packb("seed") + b"\x04")
    assert tampered != sealed
    with pytest.raises(SessionFileError, match=r"operation 1 \('build'\) is damaged: its hash differs"):
        decode_session(tampered)
    cursor_changed = sealed.replace(msgpack.packb("cursor") + b"\x01", msgpack.packb("cursor") + b"\x02")
    with pytest.raises(
        SessionFileError, match="the session's hash does not match its meta, cursor or operations"
    ):
        decode_session(cursor_changed)
    assert same(decode_session(sealed), small_doc())  # the hand-built file itself is valid


def test_limits_on_reading(monkeypatch):
    monkeypatch.setattr(ff, "MAX_OPERATIONS", 1)
    with pytest.raises(SessionFileError, match="2 operations, over the limit of 1"):
        decode_session(VALID)
    monkeypatch.setattr(ff, "MAX_OPERATIONS", 10)
    data = encode_session(body_with(meta={"a": np.zeros((3, 2, 2, 2, 2), np.float32)}))
    monkeypatch.setattr(ff, "MAX_ARRAY_BYTES", 100)
    with pytest.raises(SessionFileError, match="array of shape \\[3, 2, 2, 2, 2\\] float32 is 192 bytes"):
        decode_session(data)
    monkeypatch.setattr(ff, "MAX_ARRAY_BYTES", 2**20)
    monkeypatch.setattr(ff, "MAX_TOTAL_BYTES", 200)
    data = craft(body_with(meta={"a": np.zeros(30, np.float32), "b": np.zeros(30, np.float32)}))
    with pytest.raises(SessionFileError, match="the arrays hold over 200 bytes in all"):
        decode_session(data)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(SessionFileNotFoundError, match="no such file") as e:
        load_session(tmp_path / "nope.hairsession")
    assert isinstance(e.value, FileNotFoundError) and str(e.value).startswith(str(tmp_path))
    with pytest.raises(SessionFileError, match="is a folder, not a session file"):
        load_session(tmp_path)
    with pytest.raises(SessionFileError, match="cannot write: the folder .* does not exist"):
        save_session(tmp_path / "no" / "a.hairsession", small_doc())
    with pytest.raises(SessionFileError, match="cannot write: the path is a folder"):
        save_session(tmp_path, small_doc())


# ---------------------------------------------------------------- refusals on writing


@pytest.mark.parametrize(
    "doc, message",
    [
        ([], "a session document must be a dict, got list"),
        ({"meta": {}, "cursor": 0}, "the document has no 'operations'"),
        ({"meta": {}, "cursor": 0, "operations": [], "x": 1}, "unexpected key 'x' in the document"),
        (body_with(cursor=5), "cursor 5 is out of range 0..2"),
        (body_with(cursor=1.0), "cursor: must be an int, got float"),
        (
            body_with(operations=[{"kind": "", "params": 0, "outputs": 0}], cursor=0),
            "operations[0].kind: must be a non-empty str",
        ),
        (
            body_with(operations=[{"kind": "k", "params": 0, "outputs": 0, "hash": "x"}], cursor=0),
            "operations[0]: unexpected key 'hash'",
        ),
        (
            body_with(operations=[{"kind": "k", "params": 0, "outputs": {"field": {1, 2}}}] * 4),
            "operations[0].outputs.field: unsupported type set",
        ),
        (body_with(meta={"z": 1j}), "meta.z: unsupported type complex"),
        (body_with(meta={"z": np.int64(3)}), "meta.z: unsupported type numpy.int64 (convert numpy scalars"),
        (body_with(meta={"z": [0, object()]}), "meta.z[1]: unsupported type object"),
        (body_with(meta={"z": 2**63}), "meta.z: integer 9223372036854775808 does not fit in int64"),
        (body_with(meta={3: 1}), "meta: dict key 3 is a int, not a str"),
        (body_with(meta={"s": "\udcff"}), "meta.s: string is not valid Unicode"),
        (
            body_with(meta={"a": np.zeros(2, np.int16)}),
            "meta.a: array dtype int16 is not allowed (allowed: bool, uint8",
        ),
        (body_with(meta={"a": np.zeros(2, np.complex64)}), "array dtype complex64 is not allowed"),
        (body_with(meta={"a": np.array([None])}), "array dtype object is not allowed"),
        (body_with(meta={"a": np.zeros(2, [("x", "<f4")])}), "is not allowed"),
        (
            body_with(meta={"a": np.zeros((1,) * 33, np.uint8)}),
            "array has 33 dimensions, over the limit of 32",
        ),
    ],
    ids=lambda x: x if isinstance(x, str) else None,
)
def test_write_refusals(doc, message, tmp_path):
    p = tmp_path / "a.hairsession"
    with pytest.raises(SessionFileError) as e:
        save_session(p, doc)
    assert str(e.value) == f"{p}: {message}" or (
        str(e.value).startswith(f"{p}: ") and message in str(e.value)
    )
    assert not os.listdir(tmp_path)  # checked before anything is written


def test_write_limits(monkeypatch):
    encode_session(body_with(meta={"d": nested(31)}))  # meta itself and 31 levels inside it: fine
    with pytest.raises(SessionFileError, match=r"meta\.d(\[0\]){31}: nested deeper than 32"):
        encode_session(body_with(meta={"d": nested(32)}))
    loop = []
    loop.append(loop)
    with pytest.raises(SessionFileError, match="nested deeper than 32"):
        encode_session(body_with(meta={"loop": loop}))
    monkeypatch.setattr(ff, "MAX_OPERATIONS", 1)
    with pytest.raises(SessionFileError, match="session: 2 operations, over the limit of 1"):
        encode_session(small_doc())
    monkeypatch.setattr(ff, "MAX_ARRAY_BYTES", 20)
    with pytest.raises(SessionFileError, match=r"meta\.a: 24 bytes, over the limit of 20 bytes per value"):
        encode_session(body_with(meta={"a": np.zeros(6, np.float32)}, operations=[], cursor=0))
    monkeypatch.setattr(ff, "MAX_TOTAL_BYTES", 30)
    with pytest.raises(SessionFileError, match=r"meta\.b: the document holds over 30 bytes"):
        encode_session(body_with(meta={"a": b"x" * 20, "b": "y" * 20}, operations=[], cursor=0))


# ---------------------------------------------------------------- fuzzing


@st.composite
def mutations(draw, valid):
    data = bytearray(valid)
    for _ in range(draw(st.integers(1, 3))):
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        how = draw(st.sampled_from(["flip", "flip", "truncate", "insert", "delete", "splice"]))
        if how == "flip":
            data[i] ^= draw(st.integers(1, 255))
        elif how == "truncate":
            del data[i:]
        elif how == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=9))
        elif how == "delete":
            del data[i : i + draw(st.integers(1, 16))]
        else:
            j = draw(st.integers(0, len(data) - 1))
            data[i:i] = data[j : j + draw(st.integers(1, 32))]
    return bytes(data)


@settings(max_examples=2000, deadline=None, suppress_health_check=list(HealthCheck), database=None)
@given(mutations(VALID))
def test_fuzzed_files_are_refused_cleanly_or_read(data):
    try:
        doc = decode_session(data)
    except SessionFileError:
        return
    encode_session(doc)  # whatever reads must be writable again


# ---------------------------------------------------------------- a kill mid-save


def test_killed_mid_save_keeps_the_previous_file(tmp_path):
    path = tmp_path / "s.hairsession"
    save_session(path, small_doc())
    code = (
        "import sys, numpy as np\n"
        "from hairsketch.session.fileformat import save_session\n"
        "big = np.random.default_rng(0).random(50_000_000, dtype=np.float32)  # 200 MB\n"
        "doc = {'meta': {}, 'cursor': 1, 'operations': [{'kind': 'big', 'params': {}, 'outputs': big}]}\n"
        "print('go', flush=True)\n"
        f"save_session({str(path)!r}, doc, level=0)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    try:
        assert proc.stdout.readline() == b"go\n"
        seen, t0 = False, time.monotonic()
        while not seen and proc.poll() is None and time.monotonic() - t0 < 60:
            seen = any(f.name.endswith(".tmp") and f.stat().st_size > 0 for f in tmp_path.iterdir())
            time.sleep(0.001)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert seen and proc.returncode == -signal.SIGKILL
    assert same(load_session(path), small_doc())
    leftovers = [f for f in tmp_path.iterdir() if f != path]
    assert all(f.name.startswith(".s.hairsession.") and f.name.endswith(".tmp") for f in leftovers)
    for f in leftovers:  # the temporary file of the killed save, beside the intact session
        f.unlink()


# ---------------------------------------------------------------- migrations


def test_migration_chain_runs_in_order(monkeypatch):
    old = (
        MAGIC
        + msgpack.packb({"format": "hairsketch.session", "version": 0})
        + msgpack.packb({"info": {"a": 1}, "steps": [["view", {"yaw": 5}]], "position": 1})
    )
    with pytest.raises(SessionFileError, match="version 0 is no longer readable \\(no migration to 1\\)"):
        decode_session(old)

    def v0_to_v1(body):
        ops = [{"kind": k, "params": p, "outputs": None} for k, p in body["steps"]]
        return {"meta": body["info"], "cursor": body["position"], "operations": ops}

    monkeypatch.setitem(ff.MIGRATIONS, 0, v0_to_v1)
    doc = decode_session(old)
    assert same(
        doc,
        {
            "meta": {"a": 1},
            "cursor": 1,
            "operations": [{"kind": "view", "params": {"yaw": 5}, "outputs": None}],
        },
    )
    # a chain: with the reader at version 2, a version-0 file runs 0 -> 1 -> 2
    seen = []
    monkeypatch.setattr(ff, "VERSION", 2)
    monkeypatch.setitem(ff.MIGRATIONS, 0, lambda b: seen.append(0) or v0_to_v1(b))
    monkeypatch.setitem(
        ff.MIGRATIONS, 1, lambda b: seen.append(1) or {**b, "meta": {**b["meta"], "v2": True}}
    )
    assert decode_session(old)["meta"] == {"a": 1, "v2": True} and seen == [0, 1]
    monkeypatch.setitem(ff.MIGRATIONS, 1, lambda b: b["nope"])
    with pytest.raises(
        SessionFileError, match="cannot upgrade from version 1 to 2 \\(KeyError\\('nope'\\)\\)"
    ):
        decode_session(old)
    monkeypatch.setitem(ff.MIGRATIONS, 1, lambda b: {**b, "cursor": 9})
    with pytest.raises(
        SessionFileError, match="cursor 9 is out of range 0..1"
    ):  # migrated bodies are checked too
        decode_session(old)


# ---------------------------------------------------------------- the journal


def op(kind, i):
    return {"kind": kind, "params": {"i": i}, "outputs": {"v": np.full(4, i, np.float32)}}


def test_journal_rebuilds_the_document(tmp_path):
    p = tmp_path / "s.journal"
    with Journal.create(p, {"app": "t"}) as j:
        for i in range(3):
            j.append(op("a", i))
        j.set_cursor(1)  # undo twice
        j.set_cursor(2)  # redo
        j.append(op("b", 9))  # drops the redo branch (op 2)
        j.set_cursor(2)
        built = j.document()
    expect = {"meta": {"app": "t"}, "cursor": 2, "operations": [op("a", 0), op("a", 1), op("b", 9)]}
    assert same(built, expect)
    doc, dropped = recover_journal(p, return_dropped=True)
    assert same(doc, expect) and dropped == 0
    save_session(tmp_path / "r.hairsession", doc)  # a recovered document saves as it is
    j2 = Journal.from_document(tmp_path / "copy.journal", doc)
    j2.close()
    assert same(recover_journal(tmp_path / "copy.journal"), expect)


def test_journal_survives_a_torn_or_garbage_tail(tmp_path):
    p = tmp_path / "s.journal"
    j = Journal.create(p, {})
    j.append(op("a", 0))
    j.append(op("a", 1))
    before = j.document()
    start = p.stat().st_size
    j.append(op("b", 2))
    j.close()
    full = p.read_bytes()
    for cut in range(start, len(full)):
        p.write_bytes(full[:cut])
        doc, dropped = recover_journal(p, return_dropped=True)
        assert same(doc, before) and dropped == cut - start
    for tail in [
        b"\x00",
        os.urandom(100),
        struct.pack("<I32s", 2**31, bytes(32)),
        struct.pack("<I", 3) + hashlib.sha256(b"\xc1\xc1\xc1").digest() + b"\xc1\xc1\xc1",
    ]:
        p.write_bytes(full + tail)
        doc, dropped = recover_journal(p, return_dropped=True)
        assert same(doc, {**before, "cursor": 3, "operations": before["operations"] + [op("b", 2)]})
        assert dropped == len(tail)
    # a well-framed record that makes no sense ends the recovery too
    bad = msgpack.packb({"type": "cursor", "cursor": 9})
    p.write_bytes(full + struct.pack("<I", len(bad)) + hashlib.sha256(bad).digest() + bad)
    assert recover_journal(p)["cursor"] == 3
    # a flipped byte inside the middle record drops it and everything after it
    p.write_bytes(full[: start - 3] + bytes([full[start - 3] ^ 1]) + full[start - 2 :])
    assert len(recover_journal(p)["operations"]) == 1


def test_journal_refusals(tmp_path, monkeypatch):
    p = tmp_path / "s.journal"
    Journal.create(p, {"a": 1}).close()
    data = p.read_bytes()
    with pytest.raises(SessionFileError, match="a journal exists here already"):
        Journal.create(p, {})
    Journal.create(p, {}, overwrite=True).close()
    cases = [
        (b"", "the file is empty, not a journal"),
        (data[:20], "the journal header is truncated or damaged"),
        (data[:-1] + bytes([data[-1] ^ 1]), "the journal header is truncated or damaged"),
        (b"XXXXXXXX" + data[8:], "not a hairsketch journal"),
        (VALID, "is a session file, not a journal"),
    ]
    for content, message in cases:
        p.write_bytes(content)
        with pytest.raises(SessionFileError, match=message):
            recover_journal(p)
    header = msgpack.packb({"format": "hairsketch.journal", "version": 4, "meta": {}})
    p.write_bytes(JOURNAL_MAGIC + struct.pack("<I", len(header)) + hashlib.sha256(header).digest() + header)
    with pytest.raises(
        SessionFileError, match="journal version 4 is newer than this hairsketch reads \\(1\\); update"
    ):
        recover_journal(p)
    with pytest.raises(SessionFileNotFoundError):
        recover_journal(tmp_path / "none")
    with pytest.raises(SessionFileError, match="is a folder, not a journal"):
        recover_journal(tmp_path)
    with pytest.raises(SessionFileError, match="its folder does not exist"):
        Journal.create(tmp_path / "no" / "j", {})

    q = tmp_path / "t.journal"
    syncs = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: syncs.append(fd) or real_fsync(fd))
    j = Journal.create(q, {})
    n0, size = len(syncs), q.stat().st_size
    j.append(op("a", 0))
    assert len(syncs) == n0 + 1  # every record is on disk before append returns
    size = q.stat().st_size
    with pytest.raises(SessionFileError, match=r"operation\.outputs\.v: unsupported type set"):
        j.append({"kind": "a", "params": None, "outputs": {"v": {1}}})
    with pytest.raises(SessionFileError, match="cursor 2 is out of range 0..1"):
        j.set_cursor(2)
    assert q.stat().st_size == size  # refused records write nothing
    j.close()
    with pytest.raises(ValueError, match="the journal is closed"):
        j.append(op("a", 1))
    assert len(recover_journal(q)["operations"]) == 1


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck), database=None)
@given(data=st.data())
def test_fuzzed_journals_recover_or_refuse_cleanly(tmp_path_factory, data):
    base = tmp_path_factory.getbasetemp() / "fuzz.journal"
    if not base.exists():
        with Journal.create(base, {"m": 1}) as j:
            j.append(op("a", 0))
            j.set_cursor(0)
            j.append(op("b", 1))
    mutated = data.draw(mutations(base.read_bytes()))
    p = base.with_suffix(".mutated")
    p.write_bytes(mutated)
    try:
        doc = recover_journal(p)
    except SessionFileError:
        return
    encode_session(doc)
