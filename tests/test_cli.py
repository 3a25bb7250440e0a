import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.images import load_rgb
from hairsketch.core.strands import Strands
from hairsketch.strands.io import load_strands, save_strands

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "hair" / "wavy.data"


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A light copy of the sample: 400 strands."""
    p = tmp_path_factory.mktemp("cli") / "small.data"
    save_strands(p, load_strands(SAMPLE).subset(np.arange(0, 4000, 10)))
    return p


def test_help_lists_the_subcommands():
    r = subprocess.run([sys.executable, "-m", "hairsketch", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    for name in ("render", "maps", "convert", "voxelize", "data"):
        assert name in r.stdout


def test_render_writes_a_picture_of_hair(small, tmp_path):
    out = tmp_path / "r.png"
    assert main(["render", str(small), "--view", "30,0,0", "-o", str(out), "--size", "128"]) == 0
    img = load_rgb(out)
    assert img.shape == (128, 128, 3)
    bare = tmp_path / "bare.png"
    assert main(["render", str(small), "-o", str(bare), "--size", "128", "--no-bust"]) == 0
    assert np.abs(load_rgb(bare).astype(int) - img.astype(int)).sum() > 0


def test_convert_voxelize_and_maps(small, tmp_path):
    obj = tmp_path / "h.obj"
    assert main(["convert", str(small), str(obj)]) == 0
    a, b = load_strands(small), load_strands(obj)
    np.testing.assert_array_equal(a.points, b.points)
    field = tmp_path / "f.npz"
    assert main(["voxelize", str(small), "-o", str(field), "--scale", "half"]) == 0
    from hairsketch.core.field import OrientationField

    assert OrientationField.load(field).occupancy.any()
    pic, sk = tmp_path / "maps.png", tmp_path / "s.json"
    assert main(["maps", str(small), "-o", str(pic), "--sketch", str(sk), "--scale", "1"]) == 0
    from hairsketch.core.sketch import Sketch

    assert len(Sketch.load(sk).strokes) > 0 and load_rgb(pic).shape[1] > 4 * 128


@pytest.mark.parametrize(
    "argv, words",
    [
        (["render", "missing.data", "-o", "x.png"], "missing.data"),
        (["render", "{tmp}/bad.data", "-o", "x.png"], "bad.data"),
        (["convert", "{small}", "{tmp}/x.xyz"], ".xyz"),
        (["render", "{small}", "-o", "x.png", "--size", "5"], "--size"),
    ],
)
def test_user_errors_are_one_clear_line(argv, words, small, tmp_path, capsys):
    (tmp_path / "bad.data").write_bytes(b"\x05\x00\x00\x00garbage")
    argv = [a.format(tmp=tmp_path, small=small) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and words in err and "Traceback" not in err


def test_bad_view_is_rejected_by_the_parser(small, capsys):
    with pytest.raises(SystemExit) as e:
        main(["render", str(small), "--view", "left", "-o", "x.png"])
    assert e.value.code == 2 and "yaw,pitch,roll" in capsys.readouterr().err


def test_a_single_strand_renders(tmp_path):
    p = tmp_path / "one.obj"
    save_strands(p, Strands.from_list([[[0, 1.9, 0.1], [0, 1.7, 0.2]]]))
    assert main(["render", str(p), "-o", str(tmp_path / "o.png"), "--size", "64"]) == 0
