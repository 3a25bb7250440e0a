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
