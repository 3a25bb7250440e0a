"""`hairsketch data compare`: nearest-style distances and the side-by-side distributions."""

from __future__ import annotations

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.dataset.compare import compare, compare_plot, format_compare, load_collection, style_distance
from hairsketch.strands.io import write_data
from hairsketch.strands.styles import generate_style


def _folder(tmp_path, name, styles):
    root = tmp_path / name
    root.mkdir()
    for k, (family, seed) in enumerate(styles):
        strands, _ = generate_style(family, seed, 150, 30)
        write_data(root / f"s{k}.data", strands)
    return root


def test_style_distance_is_zero_to_itself_and_grows_with_a_shift():
    strands, _ = generate_style("bob", 0, 200, 30)
    a = strands.resampled(100).points.reshape(len(strands), 100, 3)
    assert style_distance(a, a) == 0.0
    # a shifted copy: at least the shift (the nearest root may be another strand than the same one)
    assert 0.01 - 1e-6 <= style_distance(a, a + [0.01, 0, 0]) <= 0.013


def test_compare_two_folders(tmp_path, capsys):
    a = _folder(tmp_path, "a", [("bob", 0), ("bob", 1), ("long_straight", 0)])
    b = _folder(tmp_path, "b", [("long_draped", 0), ("front_draped", 0), ("bob", 2)])
    ca, cb = load_collection(str(a), per_style=100), load_collection(str(b), per_style=100)
    r = compare(ca, cb)
    assert r["styles"] == (3, 3) and r["nearest_ab"].shape == (3,) and np.all(r["nearest_ab"] > 0)
    # drape: the front-draped style has front tips below the shoulders, the bobs none below
    assert np.nanmax(cb.drape) > 0.3 and np.isnan(ca.drape[0])
    assert np.all(r["curliness"][0] >= 1.0 - 1e-6)
    text = format_compare(r)
    assert "nearest-style distance" in text and text.count("\n") >= 8
    img = compare_plot(r, tmp_path / "h.png")
    assert img.ndim == 3 and (tmp_path / "h.png").exists()
    # the same collection against itself: distance 0, every nearest style is in the other
    same = compare(ca, ca)
    assert np.all(same["nearest_ab"] == 0.0) and same["covered_ab"] == 1.0


def test_compare_cli_and_its_errors(tmp_path, capsys):
    from hairsketch.cli import main

    a = _folder(tmp_path, "a", [("bob", 0), ("crop", 0)])
    assert main(["data", "compare", str(a), "gen:2:2", "--strands", "150", "--per-style", "50"]) == 0
    assert "gen:2:2" in capsys.readouterr().out
    assert main(["data", "compare", str(a), "gen:7"]) == 2
    assert "gen:VERSION" in capsys.readouterr().err
    assert main(["data", "compare", str(tmp_path / "nowhere"), str(a)]) == 2
    assert "neither a folder" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["data", "compare", str(empty), str(a)]) == 2
    assert "no .data" in capsys.readouterr().err


def test_data_build_flags_are_checked(tmp_path, capsys):
    from hairsketch.cli import main

    assert main(["data", "build", "--out", str(tmp_path / "x"), "--yaw-weights", "1,2"]) == 2
    assert "--yaw-weights" in capsys.readouterr().err
    assert main(["data", "build", "--out", str(tmp_path / "x"), "--yaw", "200"]) == 2
    assert "--yaw" in capsys.readouterr().err


def test_strands_with_single_vertices_are_skipped():
    s = Strands(np.array([[0, 1.8, 0], [0, 1.7, 0], [0.1, 1.7, 0]], np.float32), np.array([0, 1, 3]))
    from hairsketch.dataset.compare import _reduce

    curve, length, curly, drape = _reduce(s, np.random.default_rng(0), 10)
    assert curve.shape == (1, 100, 3) and np.isnan(drape)
