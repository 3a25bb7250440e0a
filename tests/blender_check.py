"""Import hairsketch's .abc, .usd and .obj exports into Blender (``bpy``) and measure what landed.

Run by tests/test_blender.py in a child process (``bpy`` owns its process):
``python tests/blender_check.py OUT_DIR``. Writes the exports of a sample
hairstyle, imports each into an empty Blender scene, and prints one JSON line
``BLENDER{...}`` with, per format: the object type, curve and point counts,
the bounding box in Blender's world (Z up), the mean height of roots minus
tips (positive: head up), the radius and colour attributes found, and the
path of a small Workbench render of the USD import.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COLOR = (0.5, 0.2, 0.05)  #: linear RGB given to every strand


def exports(out: Path):
    from hairsketch.core.strands import Strands
    from hairsketch.strands.io import load_strands, save_strands

    s = load_strands(ROOT / "samples" / "hair" / "wavy.data")
    s = s.subset(np.arange(0, len(s), 20))  # 200 strands
    s = Strands(
        s.points, s.offsets, np.tile(np.float32(COLOR), (len(s), 1)), np.full(len(s), 2e-3, np.float32)
    )
    paths = {}
    for ext in (".abc", ".usd", ".obj"):
        paths[ext] = out / f"hair{ext}"
        save_strands(paths[ext], s)
    return s, paths


def _world_points(obj) -> np.ndarray:
    m = np.array(obj.matrix_world)
    if obj.type == "MESH":
        p = np.array([v.co for v in obj.data.vertices], np.float64)
    else:
        p = np.array([pt.position for pt in obj.data.points], np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def _measure(obj, offsets: np.ndarray) -> dict:
    p = _world_points(obj)
    out = {"type": obj.type, "points": len(p), "bbox": [p.min(0).tolist(), p.max(0).tolist()]}
    if obj.type == "CURVES":
        curves = obj.data.curves
        out["curves"] = len(curves)
        first = np.array([c.first_point_index for c in curves])
        size = np.array([c.points_length for c in curves])
        out["head_up"] = float((p[first, 2] - p[first + size - 1, 2]).mean())
        attrs = obj.data.attributes
        out["attributes"] = sorted(a.name for a in attrs)
        if "radius" in attrs:
            out["radius"] = float(np.mean([v.value for v in attrs["radius"].data]))
        for name in ("displayColor", "groom_color", "color"):
            if name in attrs:
                vals = [
                    tuple(v.color)[:3] if hasattr(v, "color") else tuple(v.vector) for v in attrs[name].data
                ]
                out["color"] = np.mean(vals, axis=0).tolist()
                out["color_attribute"] = name
                break
    else:
        mesh = obj.data
        out["edges"] = len(mesh.edges)
        # the importer keeps the file's vertex order: strand k is vertices offsets[k] .. offsets[k+1]-1
        if len(p) == offsets[-1]:
            out["head_up"] = float((p[offsets[:-1], 2] - p[offsets[1:] - 1, 2]).mean())
        if mesh.color_attributes:
            ca = mesh.color_attributes[0]
            vals = [tuple(v.color)[:3] for v in ca.data]
            out["color"] = np.mean(vals, axis=0).tolist()
            out["color_attribute"] = f"{ca.name} ({ca.data_type}, {ca.domain})"
    return out


def main(out: Path) -> dict:
    import bpy

    strands, paths = exports(out)
    canon = strands.points.astype(np.float64)
    result = {
        "canonical": {
            "curves": len(strands),
            "points": int(strands.n_points),
            "height": float(canon[:, 1].max() - canon[:, 1].min()),
            "width": 2e-3,
            "color": list(COLOR),
        }
    }
    importers = {
        ".abc": lambda p: bpy.ops.wm.alembic_import(filepath=str(p)),
        ".usd": lambda p: bpy.ops.wm.usd_import(filepath=str(p)),
        ".obj": lambda p: bpy.ops.wm.obj_import(filepath=str(p)),
    }
    for ext, path in paths.items():
        bpy.ops.wm.read_factory_settings(use_empty=True)
        importers[ext](path)
        objs = [o for o in bpy.context.scene.objects if o.type in ("CURVES", "MESH", "CURVE")]
        if not objs:
            result[ext] = {"error": "no curves or mesh object after import"}
            continue
        result[ext] = _measure(objs[0], strands.offsets)
        if ext == ".usd":
            result["render"] = _render(bpy, objs[0], out / "blender_usd.png")
    return result


def _render(bpy, obj, path: Path) -> str:
    scene = bpy.context.scene
    p = _world_points(obj)
    centre, size = (p.min(0) + p.max(0)) / 2, float((p.max(0) - p.min(0)).max())
    cam_data = bpy.data.cameras.new("cam")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = size * 1.2
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    cam.location = (centre[0], centre[1] - 3.0, centre[2])  # in front: Blender's front is -Y
    cam.rotation_euler = (np.pi / 2, 0.0, 0.0)
    scene.camera = cam
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.color_type = "VERTEX"
    scene.render.resolution_x = scene.render.resolution_y = 160
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return str(path)


if __name__ == "__main__":
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    print("BLENDER" + json.dumps(main(out)))
