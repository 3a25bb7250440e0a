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

``.usd`` is always written as binary crate, whatever USD_DEFAULT_FILE_FORMAT
says. Blender imports BasisCurves as a Curves object; Unreal reads USD
grooms only through its USD importer (not tested here).

Reading takes every BasisCurves prim of the stage (all types, bases and
wraps: control points are read as polyline vertices), concatenated in
traversal order, each moved by its local-to-world transform, at the default
time or else the earliest time sample. Points are taken as stored: no unit
(metersPerUnit) or up-axis conversion. A strand's width is the width of its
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

from hairsketch.strands.formats.alembic import (
    check_curves,
    check_readable,
    missing_extra,
    per_strand,
    vertex_or_strand_colors,
    write_via_temp_file,
)
from hairsketch.strands.formats.common import StrandFileError, first_non_finite, locate
from hairsketch.strands.strands import Strands

__all__ = ["read_usd", "write_usd", "METERS_PER_UNIT", "USD_PACKAGE"]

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
        extent = UsdGeom.Boundable.ComputeExtentFromPlugins(curves, Usd.TimeCode.Default())
        if extent is not None:
            curves.CreateExtentAttr(extent)
        layer.Save()

    write_via_temp_file(path, suffix, write)


def read_usd(path) -> Strands:
    """Strands of every BasisCurves prim of a USD stage (see the module notes)."""
    Sdf, Usd, UsdGeom, Vt = _modules(path)
    check_readable(path)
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
    return Strands.concatenate(parts)


def _modules(path):
    """(Sdf, Usd, UsdGeom, Vt), imported now; a :class:`StrandFileError` naming the package if missing."""
    try:
        from pxr import Sdf, Usd, UsdGeom, Vt
    except ImportError as e:
        raise missing_extra(path, "USD", USD_PACKAGE, "usd", e) from e
    return Sdf, Usd, UsdGeom, Vt


def _read_curves(path, curves, xforms, time) -> Strands:
    where = str(curves.GetPath())
    points = np.array(curves.GetPointsAttr().Get(time) or [], dtype=np.float32).reshape(-1, 3)
    counts = np.array(curves.GetCurveVertexCountsAttr().Get(time) or [], dtype=np.int64).reshape(-1)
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
