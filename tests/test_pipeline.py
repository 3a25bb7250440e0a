from pathlib import Path

import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.bust import Bust
from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch
from hairsketch.pipeline import BuildError, ViewedBust, build_from_maps


def test_viewed_bust_is_the_bust_rotated():
    bust = Bust.default()
    view = View(40.0, 10.0, -5.0)
    vb = ViewedBust(bust, view)
    roots, normals = vb.scalp_roots(200, 1)
    world, world_n = bust.scalp_roots(200, 1)
    assert np.allclose(view.unapply(roots.astype(np.float64)), world, atol=1e-5)
    assert np.allclose(view.unapply_dirs(normals), world_n, atol=1e-5)
    assert np.abs(vb.sdf(roots)).max() < 2e-3  # on the surface
    inside = roots - 0.01 * normals  # just inside the (rotated) surface
    assert (vb.sdf(inside) < 0).all()
    out = vb.project_out(inside, 0.002)
    assert (vb.sdf(out) >= 0.0019).all()
    assert vb == ViewedBust(bust, view) and hash(vb) == hash(ViewedBust(bust, view))


@pytest.mark.parametrize("view", [View(), View(90.0), View(37.0, 20.0, -10.0), View(180.0)])
def test_sdf_cells_is_the_distance_at_every_cell_centre(view):
    """One affine resampling of the grid gives what looking up each cell centre gives, outside the
    bust's own grid (where the distance to it is added) included."""
    from hairsketch.core.frame import FULL

    bust = Bust.default()
    box = FULL.half()  # a box the bust's grid does not share: every path of sdf_cells
    centres = box.cell_centers()
    vb = ViewedBust(bust, view)
    fast = vb.sdf_cells(box)
    assert fast.shape == tuple(box.grid_shape) and fast.dtype == np.float32
    assert np.abs(fast - vb.sdf(centres)).max() < 1e-6
    assert (fast > 0.05).mean() > 0.3  # most of the box is far from the bust: the outside term counts
    if view.is_identity:
        assert np.array_equal(bust.sdf_cells(box), fast)


def test_build_refuses_an_empty_mask_before_anything_else():
    with pytest.raises(BuildError, match="no hair mask"):
        build_from_maps(np.zeros((2, 128, 128), np.float32), np.zeros((128, 128), bool))


def test_build_command_errors_are_one_line(tmp_path, capsys):
    sk = Sketch((128, 128), View(), mask=(np.array([[30.0, 30], [90, 30], [90, 90]]),))
    sk.save(tmp_path / "s.json")
    code = main(
        ["build", str(tmp_path / "s.json"), "-o", str(tmp_path / "h.obj"), "--s2o", str(tmp_path / "x.pt")]
    )
    err = capsys.readouterr().err
    assert code == 2 and "x.pt: no weights file" in err and "Traceback" not in err
    Sketch((128, 128), View()).save(tmp_path / "empty.json")
    assert main(["build", str(tmp_path / "empty.json"), "-o", str(tmp_path / "h.obj")]) == 2
    assert "no hair mask" in capsys.readouterr().err


SAMPLES = Path(__file__).resolve().parents[1] / "samples" / "sketches"


def test_shipped_weights_build_hair_inside_the_sketched_mask(tmp_path):
    from hairsketch.core.raster import hair_maps
    from hairsketch.pipeline import build_single_view
    from hairsketch.strands.growth import GrowthConfig

    sketch = Sketch.load(SAMPLES / "front_long_wavy.json")
    res = build_single_view(sketch, growth=GrowthConfig(n_roots=3000))
    assert res.field.shape == (3, 48, 64, 64) and res.orientation.shape == (2, 128, 128)
    assert len(res.strands) > 1000
    _, mask = sketch.rasterize(128)

    def iou(strands):
        got = hair_maps(strands, size=128, occluder_z=Bust.default().front_z(View(), 128)).mask
        return (got & mask).sum() / (got | mask).sum()

    # the eval's target (0.90 over held-out styles) is checked by `eval pipeline`; here the
    # shipped weights give 0.89 with the contour and 0.81 for the network's field alone
    alone = build_single_view(sketch, growth=GrowthConfig(n_roots=3000), contour=None)
    assert iou(res.strands) > 0.85 and iou(res.strands) > iou(alone.strands) + 0.05
    # the orientation map follows the strokes where they are drawn
    smap, _ = sketch.rasterize(128)
    on = np.abs(smap).sum(0) > 0
    cos = (smap[:, on] * res.orientation[:, on]).sum(0)
    assert np.median(cos) > 0.9


def test_build_command_writes_strands_field_and_picture(tmp_path, capsys):
    out = tmp_path / "hair.obj"
    args = ["build", str(SAMPLES / "front_bob.json"), "-o", str(out), "--roots", "500"]
    assert main([*args, "--field", str(tmp_path / "f.npz"), "--maps", str(tmp_path / "m.png")]) == 0
    assert "strands in" in capsys.readouterr().out
    from hairsketch.core.field import OrientationField
    from hairsketch.strands.io import load_strands

    assert len(load_strands(out)) > 100
    assert OrientationField.load(tmp_path / "f.npz").data.shape == (3, 48, 64, 64)
    assert (tmp_path / "m.png").stat().st_size > 10000


def test_stroke_seeds_are_the_front_cells_under_the_strokes():
    from hairsketch.core.frame import HALF
    from hairsketch.pipeline import stroke_seeds

    D, H, W = HALF.grid_shape
    fld = np.zeros((3, D, H, W), np.float32)
    fld[1, 5:20, 10, 30] = -1.0  # column (10, 30): cells d 5..19, the front one d = 19
    fld[1, 7, 40, 12] = -1.0  # column (40, 12): one cell
    strokes = np.zeros((128, 128), bool)
    strokes[20, 60:62] = True  # pixels over column (10, 30)
    strokes[81, 25] = True  # over column (40, 12)
    strokes[100, 100] = True  # over an empty column: no seed
    got = stroke_seeds(fld, strokes)
    want = HALF.grid_to_world(np.array([[19.0, 10.0, 30.0], [7.0, 40.0, 12.0]]))
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert stroke_seeds(fld, np.zeros((128, 128), bool)).shape == (0, 3)
