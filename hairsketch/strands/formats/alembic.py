"""Alembic ``.abc`` curves, laid out for Blender, Houdini and Unreal's groom importer.

Needs the optional package ``alembic3d`` (``pip install 'hairsketch[abc]'``),
imported on use: without it, reading or writing raises a
:class:`StrandFileError` that names the package. The upstream PyAlembic
module (``import alembic`` with ``alembic.Abc``) is used when ``alembic3d``
is missing.

Writing makes one Ogawa archive::

    /hair                 OXform, identity; Y up (the canonical frame)
      .userProperties     groom_version_major int16 = 1, groom_version_minor
                          int16 = 5, groom_tool string = "hairsketch"
    /hair/strands         OCurves: kLinear, kNonPeriodic, kNoBasis;
                          curvesNumVertices int32 (S,), P float32 (N, 3)
      width               float32 (N,) vertex scope: the strand width at each
                          vertex, world units of the canonical frame (a
                          diameter, like every Alembic width)
      .arbGeomParams
        groom_color       C3f (N,) vertex scope: the color at each vertex (the
                          strand color repeated, or ``Strands.colors`` per vertex)
        groom_root_uv     V2f (S,) uniform scope: :func:`groom_root_uv`
        groom_id          int32 (S,) uniform scope: 0 .. S-1

Unreal reads the groom version from the user properties of the first Xform
under the archive's top object, turns the curve widths into ``groom_width``,
and imports its units as centimetres (set the import scale to 82: about 0.82
m per unit). One static sample; no transform, no time sampling.

Reading takes every ICurves object of the archive, depth first, concatenated,
each moved by its Xform parents (their first sample; ``inheritsXforms``
false restarts from identity). Control points are read as polyline vertices
whatever the curve type. A strand's width is the width of its first vertex
(vertex scope), its curve's (uniform) or the one width (constant); the same
for ``groom_color`` (C3f or V3f), except that vertex-scope colors that vary
along a curve read as per-vertex ``Strands.colors``; missing ones read as the
defaults.
Missing, non-Alembic and damaged archives, archives without curves, counts
that do not add up and non-finite numbers raise :class:`StrandFileError`.
The Alembic library itself may crash on some damaged archives: it does not
check everything it reads.
"""

from __future__ import annotations

import os
import shutil

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.strands.formats.common import (
    StrandFileError,
    StrandFileNotFoundError,
    check_counts,
    check_writable,
    colors_from_vertices,
    first_non_finite,
    locate,
    write_file,
)

__all__ = ["read_abc", "write_abc", "groom_root_uv", "GROOM_VERSION", "ABC_PACKAGE"]

#: (major, minor) of Unreal's "Alembic for Grooms" schema that the files follow.
GROOM_VERSION = (1, 5)
#: The pip package that provides the Alembic bindings.
ABC_PACKAGE = "alembic3d"


def write_abc(path, strands: Strands) -> None:
    """Write ``strands`` as one linear OCurves under the Xform ``/hair`` (see the module notes)."""
    abc, geom, imath = _modules(path)
    check_curves(path, strands, "Alembic")
    counts = strands.counts
    s = len(strands)
    vertex, uniform = geom.GeometryScope.kVertexScope, geom.GeometryScope.kUniformScope

    def write(tmp: str) -> None:
        archive = abc.CreateArchiveWithInfo(tmp, "hairsketch", "hair strands, canonical bust frame")
        xform = geom.OXform(archive.getTop(), "hair")
        user = xform.getSchema().getUserProperties()
        abc.OInt16Property(user, "groom_version_major").setValue(GROOM_VERSION[0])
        abc.OInt16Property(user, "groom_version_minor").setValue(GROOM_VERSION[1])
        abc.OStringProperty(user, "groom_tool").setValue("hairsketch")
        curves = geom.OCurves(xform, "strands")
        schema = curves.getSchema()
        # the samples point into these arrays without holding them: keep them alive until set()
        points = imath.V3fArrayFromBuffer(np.ascontiguousarray(strands.points, np.float32))
        n_vertices = imath.IntArrayFromBuffer(counts.astype(np.int32))
        widths = imath.FloatArrayFromBuffer(np.repeat(strands.widths, counts).astype(np.float32))
        width_sample = geom.OFloatGeomParamSample(widths, vertex)
        uv_sample, normal_sample = geom.OV2fGeomParamSample(), geom.ON3fGeomParamSample()
        sample = geom.OCurvesSchemaSample(
            points,
            n_vertices,
            geom.CurveType.kLinear,
            geom.CurvePeriodicity.kNonPeriodic,
            width_sample,
            uv_sample,
            normal_sample,
            geom.BasisType.kNoBasis,
        )
        schema.set(sample)
        arb = schema.getArbGeomParams()
        colors = np.ascontiguousarray(strands.vertex_colors, np.float32)
        params = (
            (geom.OC3fGeomParam, geom.OC3fGeomParamSample, "groom_color", vertex,
             imath.C3fArray(imath.V3fArrayFromBuffer(colors))),
            (geom.OV2fGeomParam, geom.OV2fGeomParamSample, "groom_root_uv", uniform,
             imath.V2fArrayFromBuffer(groom_root_uv(strands.roots))),
            (geom.OInt32GeomParam, geom.OInt32GeomParamSample, "groom_id", uniform,
             imath.IntArrayFromBuffer(np.arange(s, dtype=np.int32))),
        )  # fmt: skip
        for param, param_sample, name, scope, values in params:
            value_sample = param_sample(values, scope)
            param(arb, name, False, scope, 1).set(value_sample)
        # the archive is written when its last Python reference goes, at return

    write_via_temp_file(path, ".abc", write)


def read_abc(path) -> Strands:
    """Strands of every ICurves object in an Alembic archive (see the module notes)."""
    abc, geom, imath = _modules(path)
    check_readable(path, "Alembic", (b"Ogawa", b"\x89HDF"))
    try:
        archive = abc.IArchive(os.fsdecode(path))
    except RuntimeError as e:
        raise StrandFileError(path, f"not an Alembic archive, or a damaged one ({e})") from None
    try:
        parts = [
            _read_curves(path, geom, abc, imath, obj, matrix)
            for obj, matrix in _curve_objects(abc, geom, archive.getTop(), np.eye(4))
        ]
    except RuntimeError as e:
        raise StrandFileError(path, f"damaged Alembic archive ({e})") from None
    if not parts:
        raise StrandFileError(path, "holds no curves (no Alembic ICurves object)")
    return Strands.concatenate(parts)


def groom_root_uv(roots: np.ndarray) -> np.ndarray:
    """A seamless scalp parametrization of strand roots, for Unreal's ``groom_root_uv``.

    roots : (S, 3) root positions in the canonical frame
    returns : (S, 2) float32 in [0, 1]

    The azimuthal equidistant projection of the root's direction from the head
    centre (``hairsketch.strands.styles.head``) seen from above: the top of the
    head maps to (0.5, 0.5), the horizontal through the centre to the circle of
    radius 0.25, straight down to radius 0.5; ``u`` grows toward +x (the
    bust's left), ``v`` toward +z (the face). No seam anywhere on the scalp.
    """
    from hairsketch.strands.styles.head import head_angles

    roots = np.asarray(roots, np.float64).reshape(-1, 3)
    azimuth, elevation = head_angles(roots)
    r = 0.5 * (0.5 - elevation / np.pi)  # 0 at the top .. 0.5 straight down
    uv = np.stack([0.5 + r * np.sin(azimuth), 0.5 + r * np.cos(azimuth)], axis=1)
    return np.clip(uv, 0.0, 1.0).astype(np.float32)


# -- shared with usd.py ------------------------------------------------------
def check_curves(path, strands: Strands, fmt: str) -> None:
    """Refuse what curve files cannot hold: non-finite numbers, strands of one vertex, int32 overflow."""
    check_writable(path, strands, colors=True, widths=True)
    counts = strands.counts
    if len(strands) and int(counts.min()) < 2:
        k = int(np.argmin(counts))
        raise StrandFileError(
            path,
            f"cannot write: strand {k} has a single vertex; {fmt} linear curves need at least 2 "
            "(drop them first: strands.subset(strands.counts >= 2))",
        )
    if strands.n_points > np.iinfo(np.int32).max:
        raise StrandFileError(path, f"cannot write: {strands.n_points} vertices exceed {fmt}'s int32 counts")


def check_readable(path, what: str = "strand", magic: tuple[bytes, ...] | None = None) -> None:
    """Raise the usual :class:`StrandFileError` for a missing, unreadable or over-budget ``path``,
    a folder, or (with ``magic``) a file that starts with none of the signatures, reading only its head."""
    from hairsketch.limits import limit, not_a, over

    if not os.path.exists(path):
        raise StrandFileNotFoundError(path)
    if os.path.isdir(path):
        raise StrandFileError(path, "is a folder, not a strand file")
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(16)
    except OSError as e:
        raise StrandFileError(path, f"cannot read the file ({e.strerror or e})") from e
    if size > limit("file_bytes"):
        raise StrandFileError(path, over("file_bytes", size, "the file has"))
    if magic is not None and not any(head.startswith(m) for m in magic):
        raise StrandFileError(path, not_a(what, head, magic[0]))


def write_via_temp_file(path, suffix: str, write) -> None:
    """Let ``write(tmp_path)`` make the file in a temporary folder, then copy it in atomically."""
    from hairsketch.fileio import check_output, temp_folder

    try:
        check_output(path)  # before the library makes anything
    except ValueError as e:
        raise StrandFileError(path, getattr(e, "problem", str(e))) from None
    with temp_folder() as folder:
        tmp = os.path.join(folder, "strands" + suffix)
        try:
            write(tmp)
        except RuntimeError as e:  # the libraries report their errors as RuntimeError
            raise StrandFileError(path, f"cannot write: {e}") from None
        with open(tmp, "rb") as src:
            write_file(path, lambda f: shutil.copyfileobj(src, f, 1 << 20))


def missing_extra(path, what: str, package: str, extra: str, error: ImportError) -> StrandFileError:
    """The error for a missing optional package; raise it ``from error``."""
    return StrandFileError(
        path, f"{what} needs the optional package {package}: pip install 'hairsketch[{extra}]' ({error})"
    )


def per_strand(path, where, name, values: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per-strand values (S, ...) from per-vertex (N, ...), per-strand (S, ...) or constant (1, ...)."""
    n, s = int(offsets[-1]), offsets.size - 1
    if len(values) == n:
        values = values[offsets[:-1]]
    elif len(values) == 1:
        values = np.repeat(values, s, axis=0)
    elif len(values) != s:
        raise StrandFileError(
            path, f"{where}: {len(values)} {name} values fit neither {n} vertices nor {s} curves"
        )
    k = first_non_finite(values)
    if k >= 0:
        raise StrandFileError(path, f"{where}: curve {k} has a non-finite {name}")
    return values.astype(np.float32)


def vertex_or_strand_colors(path, where, name, values: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``Strands.colors`` from per-vertex (N, 3), per-strand (S, 3) or constant (1, 3) colors:
    per vertex only where some strand's vertices differ (see ``colors_from_vertices``)."""
    if len(values) == int(offsets[-1]) != offsets.size - 1:
        k = first_non_finite(values)
        if k >= 0:
            c, j = locate(offsets, k)
            raise StrandFileError(path, f"{where}: curve {c} vertex {j} has a non-finite {name}")
        return colors_from_vertices(values, offsets)
    return per_strand(path, where, name, values, offsets)


# -- reading -----------------------------------------------------------------
def _modules(path):
    """(Abc, AbcGeom, imath), imported now; a :class:`StrandFileError` naming the package if missing."""
    try:
        from alembic3d import Abc, AbcGeom
    except ImportError as first:
        try:  # upstream PyAlembic, as some DCCs ship it
            from alembic import Abc, AbcGeom
        except ImportError:
            raise missing_extra(path, "Alembic .abc", ABC_PACKAGE, "abc", first) from first
    try:
        import imath
    except ImportError as e:
        raise missing_extra(path, "Alembic .abc", ABC_PACKAGE, "abc", e) from e
    return Abc, AbcGeom, imath


def _curve_objects(abc, geom, obj, matrix):
    """(ICurves object, (4, 4) row-vector matrix to world) under ``obj``, depth first."""
    for child in obj.children:
        meta = child.getMetaData()
        m = matrix
        if geom.IXform.matches(meta):
            schema = geom.IXform(child, abc.WrapExistingFlag.kWrapExisting).getSchema()
            parent = matrix if schema.getInheritsXforms() else np.eye(4)
            m = parent if schema.isConstantIdentity() else np.array(schema.getValue().getMatrix()) @ parent
        elif geom.ICurves.matches(meta):
            yield child, m
        yield from _curve_objects(abc, geom, child, m)


def _read_curves(path, geom, abc, imath, obj, matrix) -> Strands:
    schema = geom.ICurves(obj, abc.WrapExistingFlag.kWrapExisting).getSchema()
    where = obj.getFullName()
    sample = schema.getValue()
    counts = np.array(sample.getCurvesNumVertices(), dtype=np.int64).reshape(-1)
    check_counts(path, counts.size, int(counts.sum()), where)
    points = np.array(sample.getPositions(), dtype=np.float32).reshape(-1, 3)
    if counts.size and int(counts.min()) < 1:
        k = int(np.argmin(counts))
        raise StrandFileError(path, f"{where}: curve {k} has {counts[k]} vertices")
    if int(counts.sum()) != len(points):
        raise StrandFileError(
            path, f"{where}: the curves' vertex counts add up to {int(counts.sum())}, but P has {len(points)}"
        )
    if not np.array_equal(matrix, np.eye(4)):
        points = (points.astype(np.float64) @ matrix[:3, :3] + matrix[3, :3]).astype(np.float32)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    v = first_non_finite(points)
    if v >= 0:
        k, j = locate(offsets, v)
        raise StrandFileError(path, f"{where}: curve {k} vertex {j} has a non-finite coordinate")
    widths = colors = None
    param = schema.getWidthsParam()
    if param.valid():
        widths = per_strand(path, where, "width", np.array(param.getExpandedValue().getVals()), offsets)
    arb = schema.getArbGeomParams()
    header = arb.getPropertyHeader("groom_color") if arb.valid() else None
    if header is not None:
        colors = _read_color(path, where, geom, arb, header, offsets)
    return Strands(points, offsets, colors, widths)


def _read_color(path, where, geom, arb, header, offsets) -> np.ndarray:
    if geom.IC3fGeomParam.matches(header):
        c = geom.IC3fGeomParam(arb, "groom_color").getExpandedValue().getVals()
        values = np.stack([np.array(c.r), np.array(c.g), np.array(c.b)], axis=1) if len(c) else None
    elif geom.IV3fGeomParam.matches(header):
        values = np.array(geom.IV3fGeomParam(arb, "groom_color").getExpandedValue().getVals())
    else:
        raise StrandFileError(path, f"{where}: groom_color is {header.getDataType()}, not 3 float32")
    if values is None:
        values = np.zeros((0, 3), np.float32)
    return vertex_or_strand_colors(path, where, "groom_color", values.reshape(-1, 3), offsets)
