"""Strand file formats: round trips, hand-built files, damaged files, fuzzing."""

import pickle
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hairsketch.core.strands import DEFAULT_COLOR, DEFAULT_WIDTH, Strands
from hairsketch.strands.io import (
    StrandFileError,
    decode_data,
    decode_hair,
    decode_obj,
    encode_data,
    encode_hair,
    encode_obj,
    load_strands,
    save_strands,
    supported_extensions,
)

F32 = dict(width=32, allow_nan=False, allow_infinity=False)


@st.composite
def strand_sets(draw, max_strands=6, max_vertices=8):
    counts = draw(st.lists(st.integers(1, max_vertices), max_size=max_strands))
    n = sum(counts)
    pts = draw(st.lists(st.floats(**F32), min_size=3 * n, max_size=3 * n))
    colors = draw(st.lists(st.floats(0, 1, **F32), min_size=3 * len(counts), max_size=3 * len(counts)))
    widths = draw(st.lists(st.floats(0, 1, **F32), min_size=len(counts), max_size=len(counts)))
    return Strands(
        np.array(pts, np.float32).reshape(-1, 3),
        np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]),
        np.array(colors, np.float32).reshape(-1, 3),
        np.array(widths, np.float32),
    )


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


def same_geometry(a, b):
    return np.array_equal(a.offsets, b.offsets) and np.array_equal(bits(a.points), bits(b.points))


def sample():
    rng = np.random.default_rng(5)
    return Strands.from_list(
        [rng.random((4, 3)), rng.random((1, 3)), rng.random((7, 3))],
        colors=rng.random((3, 3)),
        widths=[1e-4, 2e-4, 3e-4],
    )


def raises(path, *words):
    """Context: StrandFileError whose message names the file and every word."""
    return pytest.raises(
        StrandFileError, match="(?s)" + "".join(f"(?=.*(?:{w}))" for w in (path.name, *words))
    )


# -- round trips -----------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(strand_sets())
def test_data_round_trip_positions_bit_exact(s):
    t = decode_data(encode_data(s))
    assert same_geometry(s, t)
    np.testing.assert_array_equal(t.colors, np.broadcast_to(np.float32(DEFAULT_COLOR), (len(s), 3)))
    np.testing.assert_array_equal(t.widths, np.full(len(s), DEFAULT_WIDTH, np.float32))


@settings(max_examples=60, deadline=None)
@given(strand_sets())
def test_hair_round_trip_positions_widths_colors_bit_exact(s):
    t = decode_hair(encode_hair(s))
    assert same_geometry(s, t)
    assert np.array_equal(bits(t.colors), bits(s.colors)) and np.array_equal(bits(t.widths), bits(s.widths))


@settings(max_examples=60, deadline=None)
@given(strand_sets())
def test_obj_round_trip_positions_bit_exact_colors_through_srgb(s):
    t = decode_obj(encode_obj(s))
    assert same_geometry(s, t)
    np.testing.assert_allclose(t.colors, np.clip(s.colors, 0, 1), atol=2e-6)
    np.testing.assert_array_equal(t.widths, np.full(len(s), DEFAULT_WIDTH, np.float32))
    plain = decode_obj(encode_obj(s, colors=False))
    assert same_geometry(s, plain)
    np.testing.assert_array_equal(plain.colors, np.broadcast_to(np.float32(DEFAULT_COLOR), (len(s), 3)))


@pytest.mark.parametrize("ext", [".data", ".hair", ".obj", ".OBJ"])
def test_save_load_by_extension(tmp_path, ext):
    s = sample()
    path = tmp_path / f"hair{ext}"
    save_strands(path, s)
    t = load_strands(str(path))
    assert same_geometry(s, t)
    if ext.lower() == ".obj":  # through sRGB text
        np.testing.assert_allclose(t.colors, s.colors, atol=2e-6)
    elif ext != ".data":
        np.testing.assert_array_equal(t.colors, s.colors)


def test_obj_single_vertex_strand_written_as_degenerate_line():
    text = encode_obj(Strands.from_list([np.ones((1, 3)), np.zeros((2, 3))])).decode()
    assert "l 1 1\n" in text and "l 2 3\n" in text
    assert text.count("\nv ") + text.startswith("v ") == 3


# -- hand-built files, independent of our writers ----------------------------------
def data_bytes(strands, count=None):
    out = struct.pack("<i", len(strands) if count is None else count)
    for p in strands:
        p = np.asarray(p, "<f4").reshape(-1, 3)
        out += struct.pack("<i", len(p)) + p.tobytes()
    return out


def hair_header(s, p, flags, dseg=0, thick=1.0, transp=0.0, color=(0.1, 0.2, 0.3), sig=b"HAIR"):
    return struct.pack("<4s4I5f88s", sig, s, p, flags, dseg, thick, transp, *color, b"info")


def test_data_reads_hand_built_file_and_drops_empty_strands():
    a, b = np.arange(6, dtype=np.float32).reshape(2, 3), np.array([[7, 8, 9]], np.float32)
    buf = data_bytes([a, np.zeros((0, 3)), b, np.zeros((0, 3))])
    s, index = decode_data(buf, return_index=True)
    assert len(s) == 2
    np.testing.assert_array_equal(s.points, np.concatenate([a, b]))
    np.testing.assert_array_equal(index, [0, 2])
    s2, index2 = decode_data(buf, min_vertices=2, return_index=True)
    assert len(s2) == 1 and np.array_equal(index2, [0])
    assert isinstance(decode_data(buf, min_vertices=2), Strands)
    with pytest.raises(ValueError, match="min_vertices"):
        decode_data(buf, min_vertices=0)


def test_data_uniform_fast_path_matches_general_path():
    rng = np.random.default_rng(1)
    arr = rng.random((50, 10, 3)).astype(np.float32)
    s = decode_data(data_bytes(list(arr)))
    np.testing.assert_array_equal(s.points, arr.reshape(-1, 3))
    mixed = list(arr[:49]) + [arr[49, :9]]  # last strand shorter: general path
    np.testing.assert_array_equal(decode_data(data_bytes(mixed)).counts, [10] * 49 + [9])


def test_hair_reads_hand_built_file_all_arrays():
    seg = np.array([2, 0], "<u2")  # strands of 3 and 1 points
    pts = np.arange(12, dtype="<f4")
    thick = np.array([0.5, 0.6, 0.7, 0.8], "<f4")
    transp = np.zeros(4, "<f4")
    cols = np.linspace(0, 1, 12, dtype="<f4")
    buf = hair_header(2, 4, 31) + b"".join(a.tobytes() for a in (seg, pts, thick, transp, cols))
    s = decode_hair(buf)
    np.testing.assert_array_equal(s.counts, [3, 1])
    np.testing.assert_array_equal(s.points, pts.reshape(4, 3))
    np.testing.assert_array_equal(s.widths, thick[[0, 3]])
    assert s.per_vertex_colors  # the points' colors differ along strand 0: kept per point
    np.testing.assert_array_equal(s.colors, cols.reshape(4, 3))
    np.testing.assert_array_equal(s.strand_colors[1], cols.reshape(4, 3)[3])


def test_hair_defaults_and_lowercase_signature():
    pts = np.arange(18, dtype="<f4")  # 2 strands of 2 default segments
    s = decode_hair(hair_header(2, 6, 2, dseg=2, thick=0.0025, sig=b"hair") + pts.tobytes())
    np.testing.assert_array_equal(s.counts, [3, 3])
    np.testing.assert_array_equal(s.widths, np.float32([0.0025, 0.0025]))
    np.testing.assert_allclose(s.colors, [[0.1, 0.2, 0.3]] * 2)


def test_obj_reads_hand_written_file():
    text = (
        b"# comment\r\nmtllib x.mtl\r\no hair\r\ng group\r\n"
        b"v 0 0 0 1 0 0\r\nv 1 0 0 0 1 0\r\nvn 0 0 1\r\nvt 0.5 0.5\r\n"
        b"v\t2 0 0 0 0 1 # trailing comment\r\n"
        b"l 1 2 3\r\n"
        b"l -1 -2\r\n"  # relative: vertices 3 then 2
        b"  l 2/1 \\\r\n 1/2\r\n"  # leading space, i/j pairs, a continued line
        b"l 3\r\n"  # one index: a single-vertex strand
        b"l 1 1\n"  # two equal indices: a single-vertex strand
    )
    s = decode_obj(text)
    np.testing.assert_array_equal(s.counts, [3, 2, 2, 1, 1])
    np.testing.assert_array_equal(s.points[:3], [[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    np.testing.assert_array_equal(s.strand(1), [[2, 0, 0], [1, 0, 0]])
    np.testing.assert_array_equal(s.strand(2), [[1, 0, 0], [0, 0, 0]])
    # every vertex has a color: read per vertex (the strands' first vertices give the strand colors)
    assert s.per_vertex_colors
    np.testing.assert_array_equal(s.colors, np.eye(3)[[0, 1, 2, 2, 1, 1, 0, 2, 0]])


def test_obj_line_by_line_path_agrees_with_vectorized_path():
    s = sample()
    text = encode_obj(s)
    lines = text.split(b"\n")
    second = next(i for i, ln in enumerate(lines) if ln.startswith(b"v ")) + 1  # not a root
    lines[second] = b" ".join(lines[second].split()[:4])  # drop its color: widths now mixed
    t = decode_obj(b"\n".join(lines))
    assert same_geometry(s, t) and np.array_equal(t.colors, decode_obj(text).colors)


def test_obj_mixed_colored_and_plain_vertices():
    s = decode_obj(b"v 0 0 0\nv 1 1 1 0.5 0.5 0.5\nl 1 2\nl 2 1\n")
    np.testing.assert_allclose(s.colors, [DEFAULT_COLOR, [0.21404114] * 3])  # sRGB 0.5, linear
    assert decode_obj(b"").n_strands == 0
    assert decode_obj(b"# nothing\n").n_strands == 0


# -- damaged files: one error class, naming the file and the problem -----------------
def write(tmp_path, name, data):
    path = tmp_path / name
    path.write_bytes(data)
    return path


GOOD = [np.arange(6, dtype=np.float32).reshape(2, 3), np.ones((3, 3), np.float32)]


@pytest.mark.parametrize(
    "data, words",
    [
        (b"", ["truncated"]),
        (b"\x01\x00", ["truncated"]),
        (data_bytes(GOOD)[:-5], ["truncated|remain"]),
        (data_bytes(GOOD, count=3), ["truncated"]),
        (data_bytes(GOOD, count=1), ["trailing"]),
        (data_bytes(GOOD) + b"junk", ["trailing"]),
        (struct.pack("<i", 2**31 - 1) + bytes(16), ["claims", "2147483647"]),
        (struct.pack("<i", -3), ["negative"]),
        (struct.pack("<ii", 1, -1), ["negative"]),
        (struct.pack("<ii", 1, 4_000_000) + bytes(1200), ["strand 0", "4000000", "1200 bytes remain"]),
        (data_bytes([np.array([[0, np.nan, 0]])]), ["non-finite", "strand 0"]),
        (data_bytes([GOOD[0], np.array([[0, 0, 0], [np.inf, 0, 0]])]), ["non-finite", "strand 1 vertex 1"]),
    ],
)
def test_damaged_data(tmp_path, data, words):
    path = write(tmp_path, "hair.data", data)
    with raises(path, *words):
        load_strands(path)


def good_hair():
    return encode_hair(Strands.from_list(GOOD, widths=[1e-4, 2e-4]))


def with_header(buf, **fields):
    names = ["sig", "s", "p", "flags", "dseg", "thick", "transp", "r", "g", "b", "info"]
    values = dict(zip(names, struct.unpack_from("<4s4I5f88s", buf), strict=True))
    values.update(fields)
    return struct.pack("<4s4I5f88s", *values.values()) + buf[128:]


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: good_hair()[:100], ["truncated", "header"]),
        # a 124-byte header shifts every array: the counts no longer agree
        (lambda: good_hair()[:124] + good_hair()[128:], ["claims 5 points", "add up to 2"]),
        (lambda: with_header(good_hair(), sig=b"HAIX"), ["signature"]),
        (lambda: with_header(good_hair(), p=6), ["claims 6 points", "5"]),
        (lambda: with_header(good_hair(), s=2**32 - 1), ["truncated", "4294967295 strands"]),
        (lambda: with_header(good_hair(), flags=23 | 64), ["flags"]),
        (lambda: with_header(good_hair(), flags=21), ["no points"]),
        (lambda: good_hair()[:-3], ["truncated"]),
        (lambda: good_hair() + b"\0" * 8, ["trailing"]),
        (lambda: hair_header(1, 1, 2) + np.array([0, np.nan, 0], "<f4").tobytes(), ["non-finite"]),
        (lambda: hair_header(1, 1, 6) + np.array([0, 0, 0, np.inf], "<f4").tobytes(), ["non-finite thick"]),
        (lambda: hair_header(1, 1, 2, thick=np.nan) + bytes(12), ["default thickness"]),
    ],
)
def test_damaged_hair(tmp_path, make, words):
    path = write(tmp_path, "model.hair", make())
    with raises(path, *words):
        load_strands(path)


@pytest.mark.parametrize(
    "text, words",
    [
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ["line 4", "mesh"]),
        (b"v 0 0 0\nl 1 2\n", ["line 2", "index 2", "range"]),
        (b"v 0 0 0\nl 0 1\n", ["index 0"]),
        (b"v 0 0 0\nl -2 -1\n", ["index -2", "range"]),
        (b"l -1 1\nv 0 0 0\n", ["index -1"]),
        (b"v 0 0 0\nv 1 x 0\nl 1 2\n", ["line 2", "numbers"]),
        (b"v 0 0 0\nv 1 1 0 0\nl 1 2\n", ["line 2", "3 numbers", "found 4"]),
        (b"v 0 0 0\nv 1 nan 0\nl 1 2\n", ["line 2", "non-finite"]),
        (b"v 0 0 0\nv 1 1e39 0\nl 1 2\n", ["line 2", "float32 range"]),
        (b"v 0 0 0 inf 0 0\nv 1 1 0 0 0 0\nl 1 2\n", ["line 1", "non-finite", "color"]),
        (b"v 0 0 0\nv 1 1 1\n", ["no 'l' lines"]),
        (b"v 0 0 0\nl\n", ["line 2", "at least one"]),
        (b"v 0 0 0\nl 1 1.5\n", ["line 2", "index"]),
        (b"v 0 0 0\x00\n", ["binary"]),
    ],
)
def test_damaged_obj(tmp_path, text, words):
    path = write(tmp_path, "strands.obj", text)
    with raises(path, *words):
        load_strands(path)


def test_missing_file_folder_and_unknown_extension(tmp_path):
    missing = tmp_path / "gone.hair"
    with raises(missing, "no such file"):
        load_strands(missing)
    with pytest.raises(FileNotFoundError) as info:
        load_strands(missing)
    again = pickle.loads(pickle.dumps(info.value))
    assert type(again) is type(info.value) and str(again) == str(info.value)
    folder = tmp_path / "dir.data"
    folder.mkdir()
    with raises(folder, "folder"):
        load_strands(folder)
    weird = tmp_path / "hair.xyz"
    with raises(weird, "unknown", r"\.data", r"\.hair", r"\.obj"):
        load_strands(weird)
    with raises(weird, "unknown"):
        save_strands(weird, sample())
    assert set(supported_extensions()) == {".data", ".hair", ".obj", ".abc", ".usda", ".usdc", ".usd"}


def test_write_errors(tmp_path):
    nowhere = tmp_path / "no" / "such" / "out.obj"
    with raises(nowhere, "does not exist"):
        save_strands(nowhere, sample())
    bad = Strands.from_list([np.array([[0, 0, 0], [np.nan, 0, 0]])])
    for ext in (".data", ".hair", ".obj"):
        with raises(tmp_path / f"bad{ext}", "non-finite", "strand 0 vertex 1"):
            save_strands(tmp_path / f"bad{ext}", bad)
    long = Strands.from_list([np.zeros((65537, 3))])
    with raises(tmp_path / "long.hair", "65537 points"):
        save_strands(tmp_path / "long.hair", long)
    with pytest.raises(ValueError, match="min_vertices"):
        load_strands(tmp_path / "x.obj", min_vertices=2)
    with pytest.raises(ValueError, match="colors"):
        save_strands(tmp_path / "x.hair", sample(), colors=False)


# -- fuzzing: a damaged file gives Strands or StrandFileError, nothing else ------------
FUZZ_SOURCE = Strands.from_list(
    [np.random.default_rng(2).random((n, 3)) for n in (3, 1, 5, 2)], widths=[1, 2, 3, 4]
)
INTERESTING = [0, 1, 2, 3, 65535, 65536, 2**31 - 1, 2**31, 2**32 - 1, 0x7FC00000, 0x7F800000]


@st.composite
def damaged(draw, data: bytes):
    buf = bytearray(data)
    for _ in range(draw(st.integers(0, 3))):
        if not buf:
            break
        if draw(st.booleans()):
            buf[draw(st.integers(0, len(buf) - 1))] = draw(st.integers(0, 255))
        else:  # an aligned 32-bit word set to a value that counts or floats fear
            at = 4 * draw(st.integers(0, (len(buf) - 1) // 4))
            buf[at : at + 4] = struct.pack("<I", draw(st.sampled_from(INTERESTING)))[: len(buf) - at]
    if draw(st.booleans()):
        buf = buf[: draw(st.integers(0, len(buf)))]
    if draw(st.integers(0, 4)) == 0:
        buf += draw(st.binary(min_size=1, max_size=16))
    return bytes(buf)


OBJ_ALPHABET = b"0123456789 \n\r\t-+.eEvlf/#\\nainx"


@st.composite
def damaged_text(draw, data: bytes):
    buf = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(buf)))
        char = bytes([draw(st.sampled_from(OBJ_ALPHABET))])
        op = draw(st.sampled_from(["replace", "insert", "delete"]))
        buf[at : at + (op != "insert")] = b"" if op == "delete" else char
    if draw(st.integers(0, 3)) == 0:
        buf = buf[: draw(st.integers(0, len(buf)))]
    return bytes(buf)


@pytest.mark.parametrize(
    "decode, damage",
    [
        (decode_data, damaged(encode_data(FUZZ_SOURCE))),
        (decode_hair, damaged(encode_hair(FUZZ_SOURCE))),
        (decode_obj, damaged_text(encode_obj(FUZZ_SOURCE))),
    ],
    ids=["data", "hair", "obj"],
)
def test_fuzzed_files_give_strands_or_strand_file_error(decode, damage):
    outcomes = set()

    @settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(damage)
    def check(buf):
        try:
            s = decode(buf, "fuzz.bin")
        except StrandFileError as e:
            assert str(e).startswith("fuzz.bin: ")
            outcomes.add("error")
        else:
            assert isinstance(s, Strands) and np.isfinite(s.points).all()
            outcomes.add("strands")

    check()
    assert outcomes == {"error", "strands"}


# -- the general (varied strand length) path of .data --------------------------------
def test_data_with_varied_strand_lengths_reads_exactly():
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 30, 10_000)
    pts = rng.random((counts.sum(), 3)).astype("<f4")
    buf = struct.pack("<i", counts.size) + b"".join(
        struct.pack("<i", n) + p.tobytes()
        for n, p in zip(counts, np.split(pts, np.cumsum(counts)[:-1]), strict=True)
    )
    s = decode_data(buf)
    np.testing.assert_array_equal(s.points, pts)
    np.testing.assert_array_equal(s.counts, counts[counts > 0])
