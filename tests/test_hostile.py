"""Issue 19's findings, each reproduced: small hostile files, one-line errors, no partial outputs.

Where memory is the point, the case runs in a child Python whose address
space is limited to 1 GiB (``resource.setrlimit``): before the fixes each
took from 1.4 to 49.6 GiB.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib

import msgpack
import numpy as np
import pytest
from hostile_util import (
    ROOT,
    assert_one_line_error,
    build_op,
    cli,
    doc_of,
    ext_array,
    mat5_compressed,
    raw_session,
    run_cli,
    run_cli_many,
    run_limited,
    small_strands,
    zlib_zeros,
)

from hairsketch.session.fileformat import save_session

SKETCH = ROOT / "samples" / "sketches" / "front_long_wavy.json"
WAVY = ROOT / "samples" / "hair" / "wavy.data"


def _as_ext(a: np.ndarray):
    return ext_array(a.shape, a.dtype.str, zlib.compress(a.tobytes()))


def _session(tmp_path, *ops, name="s.hairsession"):
    path = tmp_path / name
    save_session(path, doc_of(*ops))  # hashes recomputed: only the meaning is hostile
    return path


# -- memory from small files ---------------------------------------------------------------------
def test_one_strand_of_44m_points_is_refused_before_inflating(tmp_path):
    n = 44_000_000
    op = build_op(*small_strands())
    op["outputs"]["points"] = ext_array((n, 3), "<f4", zlib_zeros(12 * n))
    op["outputs"]["offsets"] = np.array([0, n], np.int64)
    op["hash"] = "0" * 64
    body = {"meta": {}, "cursor": 1, "operations": [op], "hash": "0" * 64}
    path = tmp_path / "big.hairsession"
    packed = msgpack.packb(
        body, default=lambda a: ext_array(a.shape, a.dtype.str, zlib.compress(a.tobytes()))
    )
    path.write_bytes(raw_session({}, packed))
    assert path.stat().st_size < 4 * 2**20
    res = run_cli("export", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, str(path), "HAIRSKETCH_MAX_ARRAY_BYTES", "[44000000, 3]")
    assert not (tmp_path / "x.obj").exists()


def test_20m_strands_in_31_mib_are_refused_before_inflating(tmp_path):
    n = 20_000_000
    op = build_op(*small_strands())
    op["outputs"]["points"] = ext_array((n, 3), "<f4", zlib_zeros(12 * n))
    op["outputs"]["offsets"] = ext_array((n + 1,), "<i8", zlib_zeros(8 * (n + 1)))
    op["hash"] = "0" * 64
    body = {"meta": {}, "cursor": 1, "operations": [op], "hash": "0" * 64}
    path = tmp_path / "many.hairsession"
    packed = msgpack.packb(body, default=_as_ext)
    path.write_bytes(raw_session({}, packed))
    res = run_cli("export", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, str(path), "HAIRSKETCH_MAX_ARRAY_BYTES", "[20000000, 3]")


def test_2m_strands_within_the_array_limit_meet_the_strand_limit(tmp_path):
    n = 2_000_000
    path = _session(tmp_path, build_op(np.zeros((n, 3)), np.arange(n + 1)))
    res = run_cli("export", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, str(path), "2,000,000 strands", "HAIRSKETCH_MAX_STRANDS")


def test_the_point_limit_can_be_lowered_and_raised(capsys, tmp_path, monkeypatch):
    pts, off = small_strands(50, 20)
    path = _session(tmp_path, build_op(pts, off))
    monkeypatch.setenv("HAIRSKETCH_MAX_POINTS", "999")
    res = cli(capsys, "export", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, "1,000 points", "over the limit of 999", "HAIRSKETCH_MAX_POINTS")
    monkeypatch.setenv("HAIRSKETCH_MAX_POINTS", "1000")
    res = cli(capsys, "export", path, "-o", tmp_path / "x.obj")
    assert res.returncode == 0, res.stderr


def test_a_sketch_of_100k_points_rasterizes_in_bounded_memory(tmp_path):
    # long zig-zag strokes across 4 x the image: each segment draws hundreds of samples
    rng = np.random.default_rng(0)
    strokes = [(rng.uniform(-2000, 2000, (100, 2))).round(1).tolist() for _ in range(990)]
    mask = [[[0, 0], [512, 0], [512, 512], [0, 512]]] + [
        rng.uniform(-2000, 2000, (100, 2)).round(1).tolist() for _ in range(9)
    ]
    sk = {"format": "hairsketch.sketch", "version": 1, "image_size": [512, 512],
          "view": {"yaw": 0, "pitch": 0, "roll": 0}, "mask": mask, "strokes": strokes}  # fmt: skip
    path = tmp_path / "sketch.json"
    path.write_text(json.dumps(sk))
    code = (
        "from hairsketch.core.sketch import Sketch\n"
        f"m, k = Sketch.load({str(path)!r}).rasterize()\n"
        "print(int(k.sum()), int((m != 0).any(0).sum()))\n"
    )
    res = run_limited(code, limit=2**30)
    assert res.returncode == 0, res.stderr[-3000:]
    mask_px, stroke_px = map(int, res.stdout.split())
    assert mask_px > 0 and stroke_px > 1000


def test_a_body_of_empty_lists_stops_at_the_objects_limit(tmp_path):
    n = 28 * 2**20
    body = b"\x84" + msgpack.packb("meta") + b"\x81" + msgpack.packb("x") + b"\xdd" + n.to_bytes(4, "big")
    body += b"\x90" * n + msgpack.packb("cursor") + b"\x00" + msgpack.packb("operations") + b"\x90"
    body += msgpack.packb("hash") + msgpack.packb("0" * 64)
    path = tmp_path / "lists.hairsession"
    path.write_bytes(raw_session({}, body))
    res = run_cli("export", path, "-o", tmp_path / "x.obj", timeout=60)
    assert_one_line_error(res, str(path), "HAIRSKETCH_MAX_OBJECTS")


def _field_npz(path, extra: dict | None = None, data_header=None):
    from hairsketch.core.frame import HALF

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for key, value in {
            "format": np.array("hairsketch.field"),
            "version": np.array(1),
            "data": np.zeros((3, *HALF.grid_shape), np.float32),
        }.items():
            with z.open(f"{key}.npy", "w") as f:
                np.lib.format.write_array(f, value)
        for key, (shape, payload) in (extra or {}).items():
            header = {"descr": "<f4", "fortran_order": False, "shape": shape}
            with z.open(f"{key}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array_header_1_0(f, header)
                f.write(payload)


def test_an_npz_member_that_would_inflate_to_4gib_is_never_read(tmp_path):
    path = tmp_path / "f.npz"
    _field_npz(path, {"extra": ((2**30,), bytes(1 << 20))})
    code = "from hairsketch.core.field import OrientationField\n"
    code += f"print(OrientationField.load({str(path)!r}).shape)"
    res = run_limited(code)
    assert res.returncode == 0 and "(3, 48, 64, 64)" in res.stdout, res.stderr[-2000:]


def test_an_npz_data_member_declaring_4gib_is_refused(tmp_path):
    path = tmp_path / "f.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for key, value in {"format": np.array("hairsketch.field"), "version": np.array(1)}.items():
            with z.open(f"{key}.npy", "w") as f:
                np.lib.format.write_array(f, value)
        with z.open("data.npy", "w") as f:
            np.lib.format.write_array_header_1_0(
                f, {"descr": "<f4", "fortran_order": False, "shape": (2**30,)}
            )
            f.write(bytes(1 << 16))
    res = run_cli("grow", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, str(path), "HAIRSKETCH_MAX_ARRAY_BYTES")


def test_a_wrong_shape_mat_is_refused_from_its_header(tmp_path):
    path = tmp_path / "Ori.mat"
    path.write_bytes(mat5_compressed("Ori", (512, 512, 300)))  # 629 MB of doubles once loaded
    res = run_cli("grow", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, str(path), "Ori must be", "512 x 512 x 300")


SPARSE_CASES = (
    ("sketch.json", ["HAIRSKETCH_MAX_SKETCH_BYTES"]),
    ("s.hairsession", ["not a hairsketch session"]),
    ("h.data", ["HAIRSKETCH_MAX_POINTS"]),
    ("h.hair", ["cyHair", "signature"]),
    ("h.obj", ["binary data"]),
    ("f.npz", ["signature"]),
    ("f.mat", ["not a readable MATLAB"]),
    ("h.abc", ["Alembic", "signature"]),
)


def test_a_sparse_file_is_refused_from_its_size_or_head(tmp_path):
    """900 MB of zeros (under the file limit: the signature or the budget refuses it), then 2 GB,
    as each kind of input; all in one child under the 1 GiB limit."""
    calls, expects = [], []
    for size, tag in ((900_000_000, "small"), (2_000_000_000, "big")):
        for name, words in SPARSE_CASES:
            path = tmp_path / tag / name
            path.parent.mkdir(exist_ok=True)
            with open(path, "wb") as f:
                f.truncate(size)
            if name == "sketch.json":
                calls.append(["build", path, "-o", tmp_path / "x.obj"])
            elif name.endswith((".npz", ".mat")):
                calls.append(["grow", path, "-o", tmp_path / "x.obj"])
            elif name.endswith(".hairsession"):
                calls.append(["export", path, "-o", tmp_path / "x.obj"])
            else:
                calls.append(["convert", path, tmp_path / "x.obj"])
            if tag == "big" and name not in ("sketch.json", "h.data"):
                words = ["HAIRSKETCH_MAX_FILE_BYTES"]  # over the file limit: refused from its size alone
            expects.append((path, words))
    for res, (path, words) in zip(run_cli_many(calls), expects, strict=True):
        if path.suffix == ".abc" and "alembic3d" in res.stderr:
            continue  # the optional package is missing
        assert_one_line_error(res, str(path), *words)


def test_roots_and_scale_have_a_cap(tmp_path):
    res = run_cli("grow", "--roots", "1000000000", tmp_path / "f.npz", "-o", tmp_path / "x.obj")
    assert_one_line_error(res, "--roots 1,000,000,000", "HAIRSKETCH_MAX_ROOTS")
    res = run_cli("maps", WAVY, "-o", tmp_path / "m.png", "--scale", "100000")
    assert_one_line_error(res, "--scale", "HAIRSKETCH_MAX_SCALE")
    assert not (tmp_path / "m.png").exists()


def test_roots_inside_a_session_meet_the_same_cap_in_replay(capsys, tmp_path):
    sketch = json.loads(SKETCH.read_text())
    ops = [
        {"kind": "sketch", "params": {"sketch": sketch}, "outputs": {}},
        {"kind": "build", "params": {"roots": 1_000_000_000, "seed": 0}, "outputs": {}},
    ]
    path = _session(tmp_path, *ops)
    res = cli(capsys, "replay", path)
    assert_one_line_error(res, str(path), "operation 1", "params.roots", "HAIRSKETCH_MAX_ROOTS")


# -- tracebacks instead of one-line errors -------------------------------------------------------
@pytest.mark.parametrize("outputs", [[1, 2], "text", None, 7], ids=["list", "str", "None", "int"])
def test_build_outputs_of_the_wrong_type(capsys, tmp_path, outputs):
    op = {"kind": "build", "params": {}, "outputs": outputs}
    path = _session(tmp_path, op)
    for cmd in (["export", path, "-o", tmp_path / "x.obj"], ["replay", path, "--check"]):
        res = cli(capsys, *cmd)
        assert_one_line_error(res, str(path), "operation 0", "outputs must be a mapping")
    from hairsketch.session.fileformat import Journal, SessionFileError
    from hairsketch.session.session import Session

    journal = tmp_path / "j.journal"
    j = Journal.create(journal, {})
    j.append(op)
    j.close()
    with pytest.raises(SessionFileError, match="outputs must be a mapping") as err:
        Session.recover(journal)
    assert str(journal) in str(err.value)


@pytest.mark.parametrize(
    "op,words",
    [
        ({"kind": "frobnicate", "params": {}, "outputs": {}}, ["unknown operation kind 'frobnicate'"]),
        ({"kind": "view", "params": [1, 2], "outputs": {}}, ["params must be a mapping"]),
        ({"kind": "build", "params": {"roots": [1, 2]}, "outputs": {}}, ["params.roots must be a int"]),
        ({"kind": "build", "params": {"s2o": 5}, "outputs": {}}, ["params.s2o must be a str"]),
        ({"kind": "view", "params": {"yaw": float("inf")}, "outputs": {}}, ["yaw must be a finite number"]),
    ],
    ids=["unknown-kind", "params-list", "roots-list", "s2o-int", "yaw-inf"],
)
def test_replay_meets_bad_operations_with_one_line(capsys, tmp_path, op, words):
    path = _session(tmp_path, op)
    res = cli(capsys, "replay", path, "--check")
    assert_one_line_error(res, str(path), "operation 0", *words)


def test_a_sketch_with_a_400_digit_yaw(capsys, tmp_path):
    sk = json.loads(SKETCH.read_text())
    sk["view"]["yaw"] = 10**400
    path = tmp_path / "sketch.json"
    path.write_text(json.dumps(sk))
    res = cli(capsys, "build", path, "-o", tmp_path / "x.obj")
    assert_one_line_error(res, str(path), "yaw", "401 digits")


@pytest.mark.parametrize("preset", ["nonexistent", "__class__", "__init__"])
def test_a_weights_sidecar_naming_no_preset(tmp_path, preset):
    import shutil

    from hairsketch.models.inference import WEIGHTS_DIR, load_generator
    from hairsketch.models.s2onet import WeightsError

    shutil.copy(WEIGHTS_DIR / "s2o_v2.pt", tmp_path / "w.pt")
    info = json.loads((WEIGHTS_DIR / "s2o_v2.json").read_text())
    info["train_config"]["preset"] = preset
    (tmp_path / "w.json").write_text(json.dumps(info))
    with pytest.raises(WeightsError, match="names no preset") as err:
        load_generator(tmp_path / "w.pt")
    assert str(tmp_path / "w.json") in str(err.value)


# -- unclear errors ------------------------------------------------------------------------------
def test_outputs_are_named_not_their_temporary_files(capsys, tmp_path):
    for cmd in (
        ["voxelize", WAVY, "-o", tmp_path / "missing" / "f.npz"],
        ["render", WAVY, "-o", tmp_path / "missing" / "r.png", "--size", "64"],
        ["build", SKETCH, "-o", tmp_path / "missing" / "x.obj"],
    ):
        res = cli(capsys, *cmd)
        line = assert_one_line_error(res, str(tmp_path / "missing"), "does not exist")
        assert ".tmp" not in line and "()" not in line


def test_grow_on_a_folder(capsys, tmp_path):
    (tmp_path / "d.npz").mkdir()
    res = cli(capsys, "grow", tmp_path / "d.npz", "-o", tmp_path / "x.obj")
    assert_one_line_error(res, "is a folder")


def test_a_png_as_npz_or_pt_is_named_and_never_loaded_unsafely(capsys, tmp_path):
    png = next((ROOT / "docs" / "images").glob("*.png")).read_bytes()
    (tmp_path / "f.npz").write_bytes(png)
    line = assert_one_line_error(cli(capsys, "grow", tmp_path / "f.npz", "-o", tmp_path / "x.obj"), "PNG")
    from hairsketch.models.s2onet import S2OConfig, S2OGenerator, WeightsError, load_weights

    (tmp_path / "w.pt").write_bytes(png)
    with pytest.raises(WeightsError, match="PNG") as err:
        load_weights(S2OGenerator(S2OConfig.tiny()), tmp_path / "w.pt")
    for text in (line, str(err.value)):
        assert "unsafe" not in text.lower() and "allow_pickle" not in text and "weights_only" not in text


def test_a_session_with_nan_strands_is_refused_at_load(capsys, tmp_path):
    pts, off = small_strands()
    pts[5, 1] = np.nan
    path = _session(tmp_path, build_op(pts, off))
    res = cli(capsys, "export", path, "-o", tmp_path / "x.obj")
    line = assert_one_line_error(res, str(path), "NaN", "vertex 5")
    assert "x.obj" not in line


# -- partial outputs -----------------------------------------------------------------------------
def test_maps_with_a_missing_sketch_folder_leaves_no_png(capsys, tmp_path):
    res = cli(capsys, "maps", WAVY, "-o", tmp_path / "m.png", "--sketch", tmp_path / "missing" / "s.json")
    assert_one_line_error(res, "missing")
    assert not (tmp_path / "m.png").exists()


def test_build_with_a_missing_field_folder_leaves_no_strands(capsys, tmp_path):
    res = cli(capsys, "build", SKETCH, "-o", tmp_path / "ok.obj", "--field", tmp_path / "missing" / "f.npz")
    assert_one_line_error(res, "missing")
    assert not (tmp_path / "ok.obj").exists()


def test_a_failing_write_in_a_transaction_commits_nothing(tmp_path):
    from hairsketch.fileio import atomic_write, transaction

    with pytest.raises(RuntimeError), transaction():
        atomic_write(tmp_path / "a.txt", b"a")
        raise RuntimeError("later failure")
    assert os.listdir(tmp_path) == []
    with transaction():
        atomic_write(tmp_path / "a.txt", b"a")
        assert not (tmp_path / "a.txt").exists()  # staged until the block ends
    assert (tmp_path / "a.txt").read_bytes() == b"a" and os.listdir(tmp_path) == ["a.txt"]
