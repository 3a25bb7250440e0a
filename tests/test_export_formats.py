"""Alembic and USD export: round trips, what the libraries read back, missing extras, damaged files."""

import subprocess
import sys

import numpy as np
import pytest

from hairsketch.core.strands import DEFAULT_COLOR, DEFAULT_WIDTH, Strands
from hairsketch.strands.formats.alembic import GROOM_VERSION, groom_root_uv
from hairsketch.strands.formats.usd import METERS_PER_UNIT
from hairsketch.strands.io import StrandFileError, StrandFileNotFoundError, load_strands, save_strands

USD_EXTS = [".usda", ".usdc", ".usd"]


def sample() -> Strands:
    """Five strands of 2..6 vertices near the head, each with its own color and width."""
    rng = np.random.default_rng(7)
    counts = [2, 5, 3, 6, 4]
    polylines = [np.array([0.0, 1.8, 0.0]) + rng.normal(0, 0.05, (n, 3)) for n in counts]
    colors = rng.uniform(0, 1, (len(counts), 3))
    widths = rng.uniform(5e-5, 2e-4, len(counts))
    return Strands.from_list(polylines, colors, widths)


def abc_modules():
    pytest.importorskip("alembic3d")
    from alembic3d import Abc, AbcGeom

    return Abc, AbcGeom


def pxr_modules():
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    return Usd, UsdGeom


# -- round trips ---------------------------------------------------------------
@pytest.mark.parametrize("ext", [".abc", *USD_EXTS, ".ABC", ".USDA"])
def test_round_trip_is_exact(tmp_path, ext):
    pytest.importorskip("alembic3d" if ext.lower() == ".abc" else "pxr")
    s = sample()
    path = tmp_path / f"hair{ext}"
    save_strands(path, s)
    back = load_strands(path)
    assert back.equals(s)
    assert back.points.dtype == np.float32
    empty = tmp_path / f"empty{ext}"
    save_strands(empty, Strands.empty())
    assert len(load_strands(empty)) == 0


@pytest.mark.parametrize("ext", USD_EXTS)
def test_usd_encoding_follows_the_extension(tmp_path, ext):
    pxr_modules()
    path = tmp_path / f"hair{ext}"
    save_strands(path, sample())
    head = path.read_bytes()[:9]
    assert head.startswith(b"#usda 1.0") if ext == ".usda" else head.startswith(b"PXR-USDC")


# -- what the libraries read back -------------------------------------------------
def test_alembic_layout_and_unreal_groom_attributes(tmp_path):
    Abc, AbcGeom = abc_modules()
    s = sample()
    path = tmp_path / "hair.abc"
    save_strands(path, s)
    archive = Abc.IArchive(str(path))
    top = archive.getTop()
    assert [c.getName() for c in top.children] == ["hair"]
    hair = top.getChild(0)
    assert AbcGeom.IXform.matches(hair.getMetaData())
    xform = AbcGeom.IXform(hair, Abc.WrapExistingFlag.kWrapExisting).getSchema()
    assert xform.isConstantIdentity()
    user = xform.getUserProperties()  # where Unreal looks: the first Xform under the top
    for name, value in zip(("groom_version_major", "groom_version_minor"), GROOM_VERSION, strict=True):
        header = user.getPropertyHeader(name)
        assert header.isScalar() and str(header.getDataType()) == "int16_t"
        assert Abc.IInt16Property(user, name).getValue() == value
    assert GROOM_VERSION == (1, 5)

    obj = hair.getChild(0)
    assert obj.getFullName() == "/hair/strands" and AbcGeom.ICurves.matches(obj.getMetaData())
    schema = AbcGeom.ICurves(obj, Abc.WrapExistingFlag.kWrapExisting).getSchema()
    value = schema.getValue()
    assert value.getType() == AbcGeom.CurveType.kLinear
    assert value.getWrap() == AbcGeom.CurvePeriodicity.kNonPeriodic
    positions = np.array(value.getPositions())
    assert positions.dtype == np.float32 and np.array_equal(positions, s.points)
    assert np.array_equal(np.array(value.getCurvesNumVertices()), s.counts)
    widths = schema.getWidthsParam()
    assert widths.getScope() == AbcGeom.GeometryScope.kVertexScope
    assert np.array_equal(np.array(widths.getExpandedValue().getVals()), np.repeat(s.widths, s.counts))

    arb = schema.getArbGeomParams()
    color = AbcGeom.IC3fGeomParam(arb, "groom_color")
    assert color.getScope() == AbcGeom.GeometryScope.kVertexScope
    c = color.getExpandedValue().getVals()
    rgb = np.stack([np.array(c.r), np.array(c.g), np.array(c.b)], axis=1)
    assert np.array_equal(rgb, np.repeat(s.colors, s.counts, axis=0))
    uv = AbcGeom.IV2fGeomParam(arb, "groom_root_uv")
    assert uv.getScope() == AbcGeom.GeometryScope.kUniformScope
    assert np.array_equal(np.array(uv.getExpandedValue().getVals()), groom_root_uv(s.roots))
    ids = AbcGeom.IInt32GeomParam(arb, "groom_id")
    assert ids.getScope() == AbcGeom.GeometryScope.kUniformScope
    assert str(arb.getPropertyHeader("groom_id").getDataType()) == "int32_t"
    assert np.array_equal(np.array(ids.getExpandedValue().getVals()), np.arange(len(s)))


@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_usd_layout(tmp_path, ext):
    Usd, UsdGeom = pxr_modules()
    s = sample()
    path = tmp_path / f"hair{ext}"
    save_strands(path, s)
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(METERS_PER_UNIT) == 0.82
    assert stage.GetDefaultPrim().GetPath() == "/hair"
    assert stage.GetPrimAtPath("/hair").IsA(UsdGeom.Xform)
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/hair/strands"))
    assert curves and curves.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    assert curves.GetWrapAttr().Get() == UsdGeom.Tokens.nonperiodic
    assert np.array_equal(np.array(curves.GetCurveVertexCountsAttr().Get()), s.counts)
    points = np.array(curves.GetPointsAttr().Get())
    assert points.dtype == np.float32 and np.array_equal(points, s.points)
    assert curves.GetWidthsInterpolation() == UsdGeom.Tokens.vertex
    assert np.array_equal(np.array(curves.GetWidthsAttr().Get()), np.repeat(s.widths, s.counts))
    color = curves.GetDisplayColorPrimvar()
    assert color.GetInterpolation() == UsdGeom.Tokens.vertex
    assert np.array_equal(np.array(color.Get()), np.repeat(s.colors, s.counts, axis=0))
    lo, hi = np.array(curves.GetExtentAttr().Get())
    assert (lo <= s.points.min(0)).all() and (hi >= s.points.max(0)).all()


def test_usd_reader_takes_other_interpolations_and_transforms(tmp_path):
    Usd, UsdGeom = pxr_modules()
    from pxr import Gf, Vt

    path = tmp_path / "other.usda"
    stage = Usd.Stage.CreateNew(str(path))
    root = UsdGeom.Xform.Define(stage, "/groom")
    root.AddTranslateOp().Set(Gf.Vec3d(1.0, 2.0, 3.0))
    curves = UsdGeom.BasisCurves.Define(stage, "/groom/c")
    curves.CreateCurveVertexCountsAttr(Vt.IntArray([2, 3]))
    curves.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0), (1, 2, 0)]))
    curves.CreateWidthsAttr(Vt.FloatArray([0.5]))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.uniform).Set(Vt.Vec3fArray([(1, 0, 0), (0, 0, 1)]))
    stage.GetRootLayer().Save()
    del stage
    s = load_strands(path)
    assert s.counts.tolist() == [2, 3]
    assert np.array_equal(s.points[0], [1, 2, 3]) and np.array_equal(s.points[4], [2, 4, 3])
    assert s.widths.tolist() == [0.5, 0.5]
    assert s.colors.tolist() == [[1, 0, 0], [0, 0, 1]]


def test_alembic_reader_takes_transforms_and_defaults(tmp_path):
    Abc, AbcGeom = abc_modules()
    import imath

    path = tmp_path / "bare.abc"
    points = np.array([[0, 0, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], np.float32)

    def write():
        archive = Abc.OArchive(str(path))
        xform = AbcGeom.OXform(archive.getTop(), "moved")
        move = AbcGeom.XformSample()
        move.setTranslation(imath.V3d(1.0, 2.0, 3.0))
        xform.getSchema().set(move)
        curves = AbcGeom.OCurves(xform, "c")
        pos, n = imath.V3fArrayFromBuffer(points), imath.IntArrayFromBuffer(np.array([2, 2], np.int32))
        curves.getSchema().set(AbcGeom.OCurvesSchemaSample(pos, n, AbcGeom.CurveType.kLinear))

    write()
    s = load_strands(path)
    assert np.array_equal(s.points, points + [1, 2, 3]) and s.counts.tolist() == [2, 2]
    assert np.allclose(s.colors, DEFAULT_COLOR) and np.allclose(s.widths, DEFAULT_WIDTH)


def test_groom_root_uv():
    from hairsketch.strands.styles.head import HEAD_CENTER

    dirs = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0], [0, 0, -1], [0, -1, 0.001]], np.float64)
    uv = groom_root_uv(HEAD_CENTER + 0.1 * dirs)
    assert uv.dtype == np.float32 and uv.shape == (5, 2)
    expected = [[0.5, 0.5], [0.5, 0.75], [0.75, 0.5], [0.5, 0.25], [0.5, 1.0]]
    assert np.allclose(uv, expected, atol=1e-3)
    many = groom_root_uv(np.random.default_rng(0).normal(0, 1, (200, 3)) + HEAD_CENTER)
    assert ((many >= 0) & (many <= 1)).all()


# -- errors ----------------------------------------------------------------------
def _block(monkeypatch, *modules):
    for name in modules:
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            monkeypatch.delitem(sys.modules, key)
        monkeypatch.setitem(sys.modules, name, None)  # makes `import name` raise ImportError


@pytest.mark.parametrize(
    "ext, blocked, words",
    [
        (".abc", ("alembic3d", "alembic"), ["alembic3d", r"hairsketch\[abc\]"]),
        (".usda", ("pxr",), ["usd-core", r"hairsketch\[usd\]"]),
        (".usdc", ("pxr",), ["usd-core", r"hairsketch\[usd\]"]),
    ],
)
def test_missing_extra_names_the_package(tmp_path, monkeypatch, ext, blocked, words):
    _block(monkeypatch, *blocked)
    path = tmp_path / f"hair{ext}"
    for call in (lambda: save_strands(path, sample()), lambda: load_strands(path)):
        with pytest.raises(StrandFileError) as info:
            call()
        assert str(info.value).startswith(str(path))
        for w in words:
            assert info.match(w)
    assert not path.exists()


def test_io_imports_without_the_extras():
    code = (
        "import sys\n"
        "for m in ('alembic3d', 'alembic', 'imath', 'pxr'): sys.modules[m] = None\n"
        "import hairsketch.strands.io as io\n"
        "assert {'.abc', '.usda', '.usdc', '.usd'} <= set(io.supported_extensions())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("ext", [".abc", ".usda", ".usdc"])
def test_damaged_and_foreign_files(tmp_path, ext):
    pytest.importorskip("alembic3d" if ext == ".abc" else "pxr")
    good = tmp_path / f"good{ext}"
    save_strands(good, sample())
    data = good.read_bytes()
    cases = {
        f"cut{ext}": data[: len(data) // 2],
        f"junk{ext}": b"hello, not a strand file\n" * 4,
        f"empty{ext}": b"",
    }
    for name, content in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(StrandFileError, match="damaged|not an? ") as info:
            load_strands(path)
        assert str(info.value).startswith(str(path))
    with pytest.raises(StrandFileNotFoundError, match="no such file"):
        load_strands(tmp_path / f"missing{ext}")


def test_files_without_curves(tmp_path):
    Usd, UsdGeom = pxr_modules()
    Abc, AbcGeom = abc_modules()
    usd = tmp_path / "cube.usda"
    stage = Usd.Stage.CreateNew(str(usd))
    UsdGeom.Cube.Define(stage, "/cube")
    stage.GetRootLayer().Save()
    del stage
    with pytest.raises(StrandFileError, match="no curves") as info:
        load_strands(usd)
    assert str(usd) in str(info.value)

    abc = tmp_path / "xform.abc"

    def write():
        AbcGeom.OXform(Abc.OArchive(str(abc)).getTop(), "nothing")

    write()
    with pytest.raises(StrandFileError, match="no curves"):
        load_strands(abc)


@pytest.mark.parametrize("ext", [".abc", ".usdc"])
def test_unwritable_strands(tmp_path, ext):
    pytest.importorskip("alembic3d" if ext == ".abc" else "pxr")
    stub = Strands.from_list([np.zeros((3, 3)), np.zeros((1, 3))])
    path = tmp_path / f"stub{ext}"
    with pytest.raises(StrandFileError, match="strand 1 has a single vertex"):
        save_strands(path, stub)
    nan = Strands.from_list([np.array([[0, 0, 0], [np.nan, 0, 0]])])
    with pytest.raises(StrandFileError, match="strand 0 vertex 1 has a non-finite"):
        save_strands(path, nan)
    assert not path.exists()
    with pytest.raises(StrandFileError, match="does not exist"):
        save_strands(tmp_path / "no" / f"x{ext}", sample())


def test_usd_reads_the_file_even_when_its_layer_is_open(tmp_path):
    Usd, _ = pxr_modules()
    path = tmp_path / "hair.usdc"
    save_strands(path, Strands.from_list([np.ones((4, 3))]))
    held = Usd.Stage.Open(str(path))  # e.g. an app holding the old file
    save_strands(path, sample())
    assert load_strands(path).equals(sample())
    assert held.GetPrimAtPath("/hair/strands")
