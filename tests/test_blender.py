"""Opt-in: hairsketch's .abc, .usd and .obj exports imported into Blender 5.0 (``bpy`` from PyPI).

Needs ``pip install 'hairsketch[blender]'`` (bpy 5.0.1, Python 3.11), or
``HAIRSKETCH_BPY_PATH`` naming a folder that holds ``bpy`` (``pip install
--target``). Run with ``python -m pytest -m blender tests/test_blender.py``.

What Blender does with each export, as checked here:

- all three land head up (Blender's Z), with every strand and point;
- ``.usd``: Blender applies ``metersPerUnit`` 0.82, so the hair has its true
  size; the curve radius is half the stored width in file units (Blender
  does not scale radii by metersPerUnit); ``displayColor`` arrives linear;
- ``.abc``: one unit per metre (import scale 0.82 for true size), radius half
  the width; no colour, since Blender's Alembic importer reads no groom
  attributes (Blender's limit, not ours);
- ``.obj``: a mesh of edges, one unit per metre; the sRGB vertex colours
  arrive as the linear colours we hold.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hostile_util import ROOT


def _run(tmp_path) -> dict:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [os.environ.get("HAIRSKETCH_BPY_PATH"), str(ROOT)])),
    }
    probe = subprocess.run([sys.executable, "-c", "import bpy"], env=env, capture_output=True, timeout=300)
    if probe.returncode != 0:
        pytest.skip("bpy (Blender as a Python module) is not installed: pip install 'hairsketch[blender]'")
    res = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "blender_check.py"), str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    line = next((ln for ln in res.stdout.splitlines() if ln.startswith("BLENDER")), None)
    assert line, res.stderr[-4000:]
    return json.loads(line[len("BLENDER") :])


@pytest.mark.blender
def test_exports_land_right_in_blender(tmp_path):
    r = _run(tmp_path)
    c = r["canonical"]
    for ext, scale in ((".abc", 1.0), (".usd", 0.82), (".obj", 1.0)):
        got = r[ext]
        assert got["points"] == c["points"], ext
        if ext == ".obj":
            assert got["type"] == "MESH" and got["edges"] == c["points"] - c["curves"]
        else:
            assert got["type"] == "CURVES" and got["curves"] == c["curves"]
            assert got["radius"] == pytest.approx(c["width"] / 2, rel=1e-3), ext
        assert got["head_up"] > 0.1 * c["height"], ext  # roots above tips: head up in Blender's Z
        lo, hi = np.array(got["bbox"])
        assert hi[2] - lo[2] == pytest.approx(c["height"] * scale, rel=1e-3), ext
    np.testing.assert_allclose(r[".usd"]["color"], c["color"], atol=1e-3)
    np.testing.assert_allclose(r[".obj"]["color"], c["color"], atol=1e-3)  # sRGB in the file
    assert "color" not in r[".abc"]  # Blender's Alembic importer reads no groom attributes
    from PIL import Image

    img = np.asarray(Image.open(r["render"]).convert("L"))
    assert img.shape == (160, 160) and (img < 200).mean() > 0.02  # hair drawn over the background
