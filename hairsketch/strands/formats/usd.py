"""USD ``.usda`` (text), ``.usdc`` and ``.usd`` (binary crate) BasisCurves.

Needs the optional package ``usd-core`` (``pip install 'hairsketch[usd]'``),
imported on use: without it, reading or writing raises a
:class:`StrandFileError` that names the package.

Writing makes one stage::

    upAxis = "Y", metersPerUnit = 0.82 (the canonical frame's units),
    defaultPrim = "hair"
    /hair                  Xform, no transform ops
    /hair/strands          BasisCurves: type "linear", wrap "nonperiodic"
      curveVertexCounts    int[] (S,)
      points               point3f[] (N,), float32 as in the strands
      widths               float[] (N,), interpolation "vertex": the strand
                           width at each vertex, world units (a diameter)
      primvars:displayColor  color3f[] (N,), interpolation "vertex": the
                           color (linear RGB) at each vertex (``Strands.colors``
                           per vertex, or the strand's repeated)
      extent               float3[2], from USD's own curve extent rule

      groom attributes     for Unreal's groom import, the names of its Alembic
                           groom schema: ``apiSchemas = ["GroomAPI"]`` on the
                           curves (the applied schema Unreal's USD importer
                           turns into a groom), ``primvars:groom_color``
                           (vertex), ``primvars:groom_root_uv`` (uniform
                           texCoord2f, :func:`alembic.groom_root_uv`),
                           ``primvars:groom_id`` (uniform int) and, as
                           customData of ``/hair``, groom_version_major/minor
                           and groom_tool

``.usd`` is always written as binary crate, whatever USD_DEFAULT_FILE_FORMAT
says. Blender imports BasisCurves as a Curves object and applies upAxis and
metersPerUnit (the hair arrives at 0.82 m per unit, head up). The groom
attributes are checked here only with usd-core (the stage opens, the
primvars read back); Unreal itself was not available to verify that its
importer takes them.

Reading takes every BasisCurves prim of the stage (all types, bases and
wraps: control points are read as polyline vertices), concatenated in
traversal order, each moved by its local-to-world transform, at the default
time or else the earliest time sample, then brought into the canonical frame
(:func:`to_canonical`): a stage with ``upAxis = "Z"`` (Blender's) turns Y up,
and points and widths scale by ``metersPerUnit / 0.82`` (a stage in metres,
as Blender writes, by 1.22). Metadata the stage does not author leave the
points as stored (Y up, our units), not USD's fallbacks. A strand's width is the width of its
first vertex (vertex or varying interpolation), its curve's (uniform) or the
one width (constant); the same for ``primvars:displayColor``, except that
vertex colors that vary along a curve read as per-vertex ``Strands.colors``;
missing ones read as the defaults. Missing, unreadable and non-USD files, stages without
BasisCurves, counts that do not add up and non-finite numbers raise
:class:`StrandFileError`.
"""

from __future__ import annotations

import os
import re

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.strands.formats.alembic import (
    check_curves,
    check_readable,
    missing_extra,
    per_strand,
    vertex_or_strand_colors,
    write_via_temp_file,
)
from hairsketch.strands.formats.common import StrandFileError, check_counts, first_non_finite, locate

__all__ = ["read_usd", "write_usd", "to_canonical", "METERS_PER_UNIT", "USD_PACKAGE"]

#: Metres per world unit of the canonical frame (the USC-HairSalon bust), for ``metersPerUnit``.
METERS_PER_UNIT = 0.82
#: The pip package that provides ``pxr``.
USD_PACKAGE = "usd-core"


def write_usd(path, strands: Strands) -> None:
    """Write ``strands`` as the BasisCurves ``/hair/strands`` (see the module notes).

    The extension of ``path`` picks the encoding: ``.usda`` text, ``.usdc`` and
    ``.usd`` binary.
    """
    Sdf, Usd, UsdGeom, Vt = _modules(path)
    check_curves(path, strands, "USD")
    suffix = os.path.splitext(os.fsdecode(path))[1].lower()
    counts = strands.counts

    def write(tmp: str) -> None:
        layer = Sdf.Layer.CreateNew(tmp, {"format": "usda" if suffix == ".usda" else "usdc"})
        if layer is None:
            raise RuntimeError("USD could not create the layer")
        stage = Usd.Stage.Open(layer)
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(stage, METERS_PER_UNIT)
        root = UsdGeom.Xform.Define(stage, "/hair")
        stage.SetDefaultPrim(root.GetPrim())
        curves = UsdGeom.BasisCurves.Define(stage, "/hair/strands")
        curves.CreateTypeAttr(UsdGeom.Tokens.linear)
        curves.CreateWrapAttr(UsdGeom.Tokens.nonperiodic)
        curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(counts.astype(np.int32)))
        curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(strands.points, np.float32)))
        widths = np.repeat(strands.widths, counts).astype(np.float32)
        curves.CreateWidthsAttr(Vt.FloatArray.FromNumpy(widths))
        curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
        colors = np.ascontiguousarray(strands.vertex_colors, np.float32)
        curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set(Vt.Vec3fArray.FromNumpy(colors))
        _groom_attributes(Sdf, UsdGeom, Vt, stage, curves, strands, colors)
        extent = UsdGeom.Boundable.ComputeExtentFromPlugins(curves, Usd.TimeCode.Default())
        if extent is not None:
            curves.CreateExtentAttr(extent)
        layer.Save()

    write_via_temp_file(path, suffix, write)


def _groom_attributes(Sdf, UsdGeom, Vt, stage, curves, strands: Strands, colors: np.ndarray) -> None:
    """What Unreal's groom import looks for, as far as it can be written without Unreal (module notes)."""
    from hairsketch.strands.formats.alembic import GROOM_VERSION, groom_root_uv

    prim = curves.GetPrim()
    prim.AddAppliedSchema("GroomAPI")
    pv = UsdGeom.PrimvarsAPI(prim)
    pv.CreatePrimvar("groom_color", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.vertex).Set(
        Vt.Vec3fArray.FromNumpy(colors)
    )
    pv.CreatePrimvar("groom_root_uv", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.uniform).Set(
        Vt.Vec2fArray.FromNumpy(groom_root_uv(strands.roots))
    )
    pv.CreatePrimvar("groom_id", Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.uniform).Set(
        Vt.IntArray.FromNumpy(np.arange(len(strands), dtype=np.int32))
    )
    root = stage.GetPrimAtPath("/hair")
    root.SetCustomDataByKey("groom_version_major", GROOM_VERSION[0])
    root.SetCustomDataByKey("groom_version_minor", GROOM_VERSION[1])
    root.SetCustomDataByKey("groom_tool", "hairsketch")


def read_usd(path) -> Strands:
    """Strands of every BasisCurves prim of a USD stage (see the module notes)."""
    Sdf, Usd, UsdGeom, Vt = _modules(path)
    check_readable(path, "USD", (b"PXR-USDC", b"#usda"))
    name = os.fsdecode(path)
    try:
        if Sdf.Layer.Find(name) is None:
            stage = Usd.Stage.Open(name)
        else:  # the layer is open elsewhere in this process, maybe stale: read the file afresh
            stage = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(name))
    except Exception as e:  # pxr raises Tf.ErrorException with the parser's message
        raise StrandFileError(path, f"not a USD file, or a damaged one ({_first_line(e)})") from None
    if stage is None:
        raise StrandFileError(path, "USD could not open the file")
    try:
        time = Usd.TimeCode.EarliestTime()
        xforms = UsdGeom.XformCache(time)
        parts = [
            _read_curves(path, UsdGeom.BasisCurves(prim), xforms, time)
            for prim in stage.Traverse()
            if prim.IsA(UsdGeom.BasisCurves)
        ]
    except StrandFileError:
        raise
    except Exception as e:
        raise StrandFileError(path, f"damaged USD file ({_first_line(e)})") from None
    if not parts:
        raise StrandFileError(path, "holds no curves (no USD BasisCurves prim)")
    strands = Strands.concatenate(parts)
    up = str(UsdGeom.GetStageUpAxis(stage)) if stage.HasAuthoredMetadata("upAxis") else "Y"
    mpu = METERS_PER_UNIT
    if stage.HasAuthoredMetadata("metersPerUnit"):
        mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    return to_canonical(strands, up, mpu, path)


def to_canonical(strands: Strands, up_axis: str, meters_per_unit: float, path=None) -> Strands:
    """Strands of a stage with ``upAxis`` and ``metersPerUnit`` in the canonical frame (Y up, 0.82 m).

    Z up (Blender, Houdini's default for USD from Blender) turns about x by -90 degrees:
    ``(x, y, z) -> (x, z, -y)``, so Blender's front (-Y) faces +z, the bust's face.
    Points and widths scale by ``meters_per_unit / METERS_PER_UNIT``.
    """
    if up_axis not in ("Y", "Z"):
        raise StrandFileError(path, f"upAxis {up_axis!r} is neither Y nor Z")
    if not (np.isfinite(meters_per_unit) and meters_per_unit > 0):
        raise StrandFileError(path, f"metersPerUnit {meters_per_unit!r} is not a positive number")
    scale = meters_per_unit / METERS_PER_UNIT
    if up_axis == "Y" and abs(scale - 1.0) < 1e-9:
        return strands
    p = strands.points.astype(np.float64)
    if up_axis == "Z":
        p = np.stack([p[:, 0], p[:, 2], -p[:, 1]], axis=1)
    points = (p * scale).astype(np.float32)
    return Strands(points, strands.offsets, strands.colors, (strands.widths * scale).astype(np.float32))


def _modules(path):
    """(Sdf, Usd, UsdGeom, Vt), imported now; a :class:`StrandFileError` naming the package if missing."""
    try:
        from pxr import Sdf, Usd, UsdGeom, Vt
    except ImportError as e:
        raise missing_extra(path, "USD", USD_PACKAGE, "usd", e) from e
    return Sdf, Usd, UsdGeom, Vt


def _read_curves(path, curves, xforms, time) -> Strands:
    where = str(curves.GetPath())
    counts = np.array(curves.GetCurveVertexCountsAttr().Get(time) or [], dtype=np.int64).reshape(-1)
    check_counts(path, counts.size, int(counts.sum()), where)
    points = np.array(curves.GetPointsAttr().Get(time) or [], dtype=np.float32).reshape(-1, 3)
    if counts.size and int(counts.min()) < 1:
        k = int(np.argmin(counts))
        raise StrandFileError(path, f"{where}: curve {k} has {counts[k]} vertices")
    if int(counts.sum()) != len(points):
        raise StrandFileError(
            path,
            f"{where}: curveVertexCounts add up to {int(counts.sum())}, but there are {len(points)} points",
        )
    matrix = np.array(xforms.GetLocalToWorldTransform(curves.GetPrim()))
    if not np.array_equal(matrix, np.eye(4)):
        points = (points.astype(np.float64) @ matrix[:3, :3] + matrix[3, :3]).astype(np.float32)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    v = first_non_finite(points)
    if v >= 0:
        k, j = locate(offsets, v)
        raise StrandFileError(path, f"{where}: curve {k} vertex {j} has a non-finite coordinate")
    widths = colors = None
    w = curves.GetWidthsAttr().Get(time)
    if w is not None and len(w):
        widths = per_strand(path, where, "width", np.array(w, dtype=np.float32), offsets)
    primvar = curves.GetDisplayColorPrimvar()
    c = primvar.ComputeFlattened(time) if primvar and primvar.HasValue() else None
    if c is not None and len(c):
        colors = vertex_or_strand_colors(
            path, where, "displayColor", np.array(c, dtype=np.float32).reshape(-1, 3), offsets
        )
    return Strands(points, offsets, colors, widths)


def _first_line(e: Exception) -> str:
    """The message of a pxr error, without its C++ function and source location."""
    lines = [line.strip() for line in str(e).splitlines() if line.strip()]
    if not lines:
        return type(e).__name__
    m = re.match(r"Error in '.*?' at line \d+ in file .*? : '(.*)'\)?$", lines[0])
    return m.group(1) if m else lines[0]
