"""Issue 19: replay --check that sees what it should, atomic writes, and foreign files (fast, in-process)."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import warnings

import numpy as np
import pytest
from hostile_util import ROOT, cli

from hairsketch.core.frame import FULL
from hairsketch.core.strands import DEFAULT_WIDTH, Strands
from hairsketch.session.operations import strands_outputs
from hairsketch.session.replay import Tolerances, compare_outputs, strand_distance
from hairsketch.strands.io import load_strands, save_strands

WAVY = ROOT / "samples" / "hair" / "wavy.data"


def _failed(stored: Strands, new: Strands) -> list[str]:
    return [f.name for f in compare_outputs(strands_outputs(stored), strands_outputs(new)) if not f.ok]


@pytest.fixture(scope="module")
def hair() -> Strands:
    s = load_strands(WAVY)
    rng = np.random.default_rng(0)
    return Strands(s.points, s.offsets, rng.uniform(0, 1, (len(s), 3)).astype(np.float32), s.widths)


# -- replay --check ------------------------------------------------------------------------------
def test_check_passes_on_identical_strands(hair):
    assert _failed(hair, hair) == []


def test_check_sees_changed_colours(hair):
    other = Strands(hair.points, hair.offsets, np.clip(hair.colors + 0.05, 0, 1), hair.widths)
    assert _failed(hair, other) == ["strand colour max error"]


def test_check_sees_widths_times_ten(hair):
    other = Strands(hair.points, hair.offsets, hair.colors, hair.widths * 10)
    assert _failed(hair, other) == ["width max error"]


def test_check_sees_one_strand_moved_41_cm(hair):
    pts = hair.points.copy()
    pts[hair.offsets[7] : hair.offsets[8]] += np.float32([0.5, 0, 0])  # 0.5 units = 41 cm
    other = Strands(pts, hair.offsets, hair.colors, hair.widths)
    assert strand_distance(hair, other) < Tolerances().points  # the mean hides it ...
    assert _failed(hair, other) == ["strand max distance"]  # ... the max does not


def test_check_sees_deleted_recorded_strands(hair):
    stored = {k: v for k, v in strands_outputs(hair).items() if k not in ("points", "offsets")}
    figs = compare_outputs(stored, strands_outputs(hair))
    assert [f.name for f in figs if not f.ok] == ["recorded strands missing"]
    figs = compare_outputs({"field": np.zeros(3)}, {"field": np.zeros(3), "extra": 1})
    assert [f.name for f in figs if not f.ok] == ["extra recorded missing"]


def _shared_roots(n_roots: int = 1512, per_root: int = 3) -> Strands:
    """Strands in groups sharing one root, fanning out in different directions."""
    rng = np.random.default_rng(1)
    roots = np.array([0.0, 1.75, 0.0]) + rng.normal(0, 0.05, (n_roots, 3))
    dirs = rng.normal(0, 1, (n_roots, per_root, 3))
    dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
    t = np.linspace(0, 0.3, 20)
    pts = roots[:, None, None, :] + t[None, None, :, None] * dirs[:, :, None, :]
    return Strands.from_array(pts.reshape(-1, 20, 3).astype(np.float32))


def test_dropping_1_of_4536_strands_with_shared_roots_passes():
    a = _shared_roots()
    assert len(a) == 4536
    keep = np.ones(len(a), bool)
    keep[1000] = False
    b = a.subset(keep)
    assert _failed(a, b) == []  # the count is within 1 %, and the others match exactly
    c = a.subset(np.arange(len(a)) % 40 != 0)  # 2.5 % dropped: over the count tolerance
    assert _failed(a, c) == ["strand count"]


# -- atomic writes -------------------------------------------------------------------------------
def test_saving_over_a_0600_file_keeps_its_mode(tmp_path, hair):
    path = tmp_path / "h.data"
    path.write_bytes(b"old")
    os.chmod(path, 0o600)
    save_strands(path, hair)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert len(load_strands(path)) == len(hair)


def test_saving_through_a_symlink_writes_its_target(tmp_path, hair):
    target = tmp_path / "real" / "h.data"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "link.data"
    link.symlink_to(target)
    save_strands(link, hair)
    assert link.is_symlink() and len(load_strands(target)) == len(hair)
    assert sorted(os.listdir(target.parent)) == ["h.data"]


def test_stale_temporary_files_of_a_killed_writer_are_removed(tmp_path, hair):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".h.data.{pid}.abc123.tmp"
    stale.write_bytes(b"torn")
    alive = tmp_path / f".h.data.{os.getpid()}.zzz999.tmp"  # ours: left alone
    alive.write_bytes(b"in progress")
    save_strands(tmp_path / "h.data", hair)
    assert not stale.exists() and alive.exists()


def test_stale_temporary_folders_are_removed(tmp_path, monkeypatch):
    import tempfile

    from hairsketch.fileio import temp_folder

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True)
    stale = tmp_path / f"hairsketch-{int(dead.stdout)}-x1y2"
    stale.mkdir()
    (stale / "strands.abc").write_bytes(b"half")
    with temp_folder() as folder:
        assert os.path.isdir(folder) and not stale.exists()
    assert not os.path.exists(folder)


# -- foreign files -------------------------------------------------------------------------------
def test_usd_reader_converts_z_up_and_metres(tmp_path, hair):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom, Vt

    path = tmp_path / "blender.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    curves = UsdGeom.BasisCurves.Define(stage, "/hair")
    p = hair.points.astype(np.float64) * 0.82  # metres
    blender = np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)  # Z up, the face toward -Y
    curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(blender.astype(np.float32)))
    curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(hair.counts.astype(np.int32)))
    curves.CreateTypeAttr("linear")
    stage.GetRootLayer().Save()
    back = load_strands(path)
    np.testing.assert_allclose(back.points, hair.points, atol=2e-6)


def test_obj_colours_are_written_in_srgb(tmp_path):
    s = Strands(np.zeros((2, 3), np.float32), [0, 2], np.float32([[0.2, 0.0, 1.0]]))
    save_strands(tmp_path / "h.obj", s)
    first_v = next(ln for ln in (tmp_path / "h.obj").read_text().splitlines() if ln.startswith("v "))
    r, g, b = map(float, first_v.split()[4:])
    assert abs(r - 0.48453) < 1e-4 and g == 0 and b == 1  # sRGB of linear 0.2
    np.testing.assert_allclose(load_strands(tmp_path / "h.obj").colors, s.colors, atol=2e-6)


def test_a_hair_file_with_an_implausible_default_thickness(tmp_path):
    import struct

    header = struct.pack("<4s4I5f88s", b"HAIR", 1, 2, 2, 1, 1.0, 1.0, 0.5, 0.5, 0.5, b"")
    path = tmp_path / "real.hair"
    path.write_bytes(header + np.float32([0, 1.7, 0, 0, 1.6, 0]).tobytes())
    from hairsketch.limits import InputWarning

    with pytest.warns(InputWarning, match="default thickness 1 is not a plausible"):
        s = load_strands(path)
    assert s.widths[0] == np.float32(DEFAULT_WIDTH)
    plausible = path.with_name("ok.hair")
    plausible.write_bytes(header.replace(struct.pack("<f", 1.0) * 2, struct.pack("<ff", 0.002, 1.0), 1)
                          + np.float32([0, 1.7, 0, 0, 1.6, 0]).tobytes())  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_strands(plausible).widths[0] == np.float32(0.002)


def test_strands_in_another_frame_warn_and_fit(capsys, tmp_path, hair):
    cm = Strands(hair.points * 100 + np.float32([0, 0, 50]), hair.offsets, hair.colors, hair.widths)
    save_strands(tmp_path / "cm.data", cm)
    res = cli(capsys, "voxelize", tmp_path / "cm.data", "-o", tmp_path / "f.npz")
    assert res.returncode == 0, res.stderr
    assert "warning" in res.stderr and "outside the volume box" in res.stderr and "bounding box" in res.stderr
    assert "from the scalp" in res.stderr and "--fit" in res.stderr and "0 occupied" in res.stdout
    res = cli(capsys, "voxelize", tmp_path / "cm.data", "-o", tmp_path / "f.npz", "--fit")
    assert res.returncode == 0 and "warning" not in res.stderr, res.stderr
    occupied = int(res.stdout.split(": ")[1].split()[0])
    assert occupied > 1000
    res = cli(capsys, "grow", tmp_path / "f.npz", "-o", tmp_path / "g.obj", "--roots", "50")
    assert res.returncode == 0 and "warning" not in res.stderr, res.stderr


def test_an_empty_field_warns(capsys, tmp_path):
    from hairsketch.core.field import OrientationField

    OrientationField.zeros(FULL).save(tmp_path / "z.npz")
    res = cli(capsys, "grow", tmp_path / "z.npz", "-o", tmp_path / "g.obj", "--roots", "20")
    assert "warning" in res.stderr and "no occupied cell" in res.stderr, res.stderr


def test_help_lists_every_format():
    from hairsketch.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in ("convert", "render", "voxelize", "maps", "grow", "build", "export"):
        text = sub.choices[name].format_help()
        for ext in (".obj", ".data", ".hair", ".abc", ".usd"):
            assert ext in text, (name, ext)


def test_usd_export_carries_unreal_groom_attributes(tmp_path, hair):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    save_strands(tmp_path / "h.usdc", hair)
    stage = Usd.Stage.Open(str(tmp_path / "h.usdc"))
    prim = stage.GetPrimAtPath("/hair/strands")
    assert "GroomAPI" in prim.GetPrimTypeInfo().GetAppliedAPISchemas()  # unregistered in usd-core
    pv = UsdGeom.PrimvarsAPI(prim)
    assert len(pv.GetPrimvar("groom_color").Get()) == hair.n_points
    assert len(pv.GetPrimvar("groom_root_uv").Get()) == len(hair)
    assert list(pv.GetPrimvar("groom_id").Get())[:3] == [0, 1, 2]
    assert stage.GetPrimAtPath("/hair").GetCustomDataByKey("groom_version_major") == 1
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 0.82
    back = load_strands(tmp_path / "h.usdc")  # our own metadata: no conversion on the way back
    np.testing.assert_array_equal(back.points, hair.points)


def test_rendering_strands_in_another_frame_stays_bounded(tmp_path, hair):
    from hostile_util import run_cli

    far = Strands(hair.points * 100 + np.float32([0, 0, 50]), hair.offsets, hair.colors, hair.widths)
    save_strands(tmp_path / "cm.data", far)
    res = run_cli("render", tmp_path / "cm.data", "-o", tmp_path / "r.png", "--size", "128")
    assert res.returncode == 0 and "outside the volume box" in res.stderr, res.stderr[-2000:]
