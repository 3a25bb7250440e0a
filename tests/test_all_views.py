"""The all-views metrics (issue 18) on hand-built cases whose answer is known, and the CLI."""

import json

import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, HALF, IMAGE_SIZE
from hairsketch.core.raster import hair_maps, strand_mask
from hairsketch.core.strands import Strands
from hairsketch.eval.all_views import (
    VIEWS,
    bare_scalp,
    curvature_ratio,
    gap_pixels,
    hem_profile,
    hem_profile_strands,
    hem_steps,
    mean_curvature,
    scalp_pixels,
    see_through,
    stroke_angle,
    thin_hair,
    tip_lock,
)


@pytest.fixture(scope="module")
def buzz():
    """A buzz cut: 8,000 strands 1.5 cm long along the scalp normals, and their roots."""
    bust = Bust.default()
    roots, normals = bust.scalp_roots(8000, seed=3)
    t = np.linspace(0.0, 0.018, 4)[None, :, None]
    pts = (roots[:, None, :] + normals[:, None, :] * t).reshape(-1, 3)
    return bust, Strands(pts.astype(np.float32), np.arange(0, len(pts) + 1, 4)), roots


def _mask(strands, bust, view):
    return hair_maps(strands.rotated(view), IMAGE_SIZE, FULL, bust.front_z(view, IMAGE_SIZE)).mask


@pytest.mark.parametrize("name", ["side", "back"])
def test_a_bald_patch_is_the_share_of_the_scalp_it_removed(buzz, name):
    bust, hair, roots = buzz
    view = VIEWS[name]
    body, scalp = scalp_pixels(bust, view)
    assert scalp.any() and (scalp <= body).all()
    full = _mask(hair, bust, view)
    assert bare_scalp(full, full, scalp) == 0.0
    # the hair off the lower back of the head (the nape, below y = 1.76): bald there
    patch = roots[:, 1] < 1.76
    bald = _mask(hair.subset(np.flatnonzero(~patch)), bust, view)
    # the patch's share of the covered scalp pixels, from the pixels' own world points
    z = bust.front_z(view, IMAGE_SIZE)
    want = scalp & full
    xy = FULL.pixel_centers(IMAGE_SIZE)[want]
    world = view.unapply(np.column_stack([xy, z[want]]))
    share = float((world[:, 1] < 1.76).mean())
    assert share > 0.1
    got = bare_scalp(bald, full, scalp)
    assert abs(got - share) < 0.06, (got, share)


def test_bare_scalp_ignores_scalp_the_true_hair_leaves_bare():
    scalp = np.zeros((8, 8), bool)
    scalp[2:6, 2:6] = True
    true = np.zeros((8, 8), bool)
    true[2:4, 2:6] = True  # the truth covers the top half of the scalp only
    built = true.copy()
    assert bare_scalp(built, true, scalp) == 0.0
    built[2, 2:6] = False
    assert bare_scalp(built, true, scalp) == pytest.approx(0.5)
    assert np.isnan(bare_scalp(built, np.zeros_like(true), scalp))


def _back_view_scene():
    """A back view: a bust (neck and shoulders) and long hair closed over the neck."""
    bust = np.zeros((128, 128), bool)
    bust[30:75, 44:84] = True  # head
    bust[75:100, 56:72] = True  # neck
    bust[100:, 20:108] = True  # shoulders
    hair = np.zeros((128, 128), bool)
    hair[25:110, 38:90] = True
    return hair, bust


def test_closed_hair_shows_no_gap():
    hair, bust = _back_view_scene()
    assert not gap_pixels(hair, bust).any()
    assert see_through(hair, bust, where=hair) == 0.0


def test_a_vertical_slit_shows_through():
    hair, bust = _back_view_scene()
    slit = hair.copy()
    slit[60:110, 50:53] = False  # 3 px wide, between side hair and neck, down to the shoulders
    gaps = gap_pixels(slit, bust)
    assert gaps[60:110, 50:53].all() and not gaps[~(~slit & hair)].any()
    assert see_through(slit, bust, where=hair) == pytest.approx(150 / hair.sum())
    # a slit that the true hair has too does not count
    assert see_through(slit, bust, where=slit) == 0.0


def test_thin_hair_counts_the_interior_few_strands_cross():
    hair = np.zeros((40, 40), bool)
    hair[10:30, 10:30] = True  # interior: 18 x 18 pixels
    counts = np.where(hair, 50, 0)
    assert thin_hair(counts, hair) == 0.0
    counts[20, 10:30] = 2  # a row of strings across the lock
    counts[10, 10:30] = 1  # its rim does not count
    assert thin_hair(counts, hair) == pytest.approx(18 / 18**2)
    assert np.isnan(thin_hair(counts, np.zeros((40, 40), bool)))


def test_a_wide_gap_between_side_hair_and_neck_is_a_hole():
    hair, bust = _back_view_scene()
    gap = hair.copy()
    gap[78:100, 40:56] = False  # 16 px of background between the side hair and the neck
    gap[78:100, 72:88] = False
    gaps = gap_pixels(gap, bust)
    assert gaps[78:100, 40:56].all() and gaps[78:100, 72:88].all()
    assert see_through(gap, bust, where=hair) > 0.1


def test_hair_framing_a_face_has_no_gap():
    """A front view: side hair beside the neck, open to the image's side: nothing enclosed."""
    bust = np.zeros((128, 128), bool)
    bust[30:75, 44:84] = True
    bust[75:128, 56:72] = True
    hair = np.zeros((128, 128), bool)
    hair[22:34, 40:88] = True  # the top
    hair[34:90, 36:44] = True  # side locks beside the face
    hair[34:90, 84:92] = True
    assert not gap_pixels(hair, bust).any()


def _hanging(tips_y: np.ndarray, x: np.ndarray) -> Strands:
    """Vertical strands from y = 1.9 down to ``tips_y``, at ``x``, in the view frame."""
    t = np.linspace(0.0, 1.0, 30)[None, :]
    y = 1.9 + (tips_y[:, None] - 1.9) * t
    pts = np.stack([np.repeat(x[:, None], 30, 1), y, np.zeros_like(y)], -1).reshape(-1, 3)
    return Strands(pts.astype(np.float32), np.arange(0, len(pts) + 1, 30))


def test_a_stair_step_hem_is_seen_at_the_voxel_scale():
    """A V-shaped hem, smooth, cut at the half box's voxel boundaries, or with random tip
    lengths (up to about a voxel, like true hair)."""
    x = np.linspace(-0.25, 0.25, 3000)
    smooth = 1.45 + 0.6 * np.abs(x) + 0.01 * np.sin(x * 30.0)
    cell = HALF.cell
    stair = HALF.origin[1] + np.floor((smooth - HALF.origin[1]) / cell) * cell
    rough = smooth + np.random.default_rng(0).uniform(0.0, cell, len(x))
    ppv = cell / (FULL.shape[0] * FULL.cell / 256)
    assert ppv == pytest.approx(4.0)
    figures = {}
    for name, tips in (("smooth", smooth), ("stair", stair), ("rough", rough)):
        prof = hem_profile_strands(_hanging(tips, x))
        assert np.isfinite(prof[60:190]).all()
        # the same profile as the mask's lowest pixels
        mask_prof = hem_profile(strand_mask(_hanging(tips, x), 256))
        ok = np.isfinite(prof) & np.isfinite(mask_prof)
        assert np.abs(np.floor(prof[ok]) - mask_prof[ok]).max() <= 1
        figures[name] = hem_steps(prof, ppv)
    assert figures["smooth"] < 0.02
    assert figures["stair"] > 0.15
    assert figures["rough"] < 0.08
    assert np.isnan(hem_steps(np.full(256, np.nan), ppv))
    # the stair's tips all end on the voxel rows; the smooth and rough ones anywhere
    assert tip_lock(_hanging(stair, x), cell=cell) > 0.99
    assert tip_lock(_hanging(smooth, x), cell=cell) < 0.1
    assert tip_lock(_hanging(rough, x), cell=cell) < 0.1
    assert np.isnan(tip_lock(Strands.empty()))


def _helix(n=50, turns=4.0, radius=0.01, length=0.3, vertices=200):
    t = np.linspace(0.0, 1.0, vertices)
    pts = []
    for k in range(n):
        a = 2 * np.pi * turns * t + k
        pts.append(np.stack([k * 0.01 + radius * np.cos(a), 1.9 - length * t, radius * np.sin(a)], -1))
    return Strands.from_list(pts)


def test_curvature_ratio_of_a_helix():
    helix = _helix()
    straight = _helix(radius=0.0)
    assert curvature_ratio(helix, helix) == pytest.approx(1.0)
    assert mean_curvature(straight) == pytest.approx(0.0, abs=1e-9)
    assert curvature_ratio(straight, helix) < 0.02
    # a looser helix (radius halved) curls less
    assert 0.3 < curvature_ratio(_helix(radius=0.005), helix) < 0.8
    assert np.isnan(curvature_ratio(helix, straight))


def test_stroke_angle_reads_reversed_and_missing_strokes():
    sketch = np.zeros((2, 16, 16), np.float32)
    sketch[1, 4:12, 8] = 1.0
    assert stroke_angle(sketch, sketch) == pytest.approx(0.0, abs=1e-3)
    assert stroke_angle(sketch, -sketch) == pytest.approx(180.0, abs=1e-3)
    assert stroke_angle(sketch, np.zeros_like(sketch)) == pytest.approx(90.0)
    assert np.isnan(stroke_angle(np.zeros_like(sketch), sketch))
    # only the stroke pixels inside ``where``: the upper half agrees, the lower half is reversed
    built = sketch.copy()
    built[1, 8:12, 8] = -1.0
    upper = np.zeros((16, 16), bool)
    upper[:8] = True
    assert stroke_angle(sketch, built) == pytest.approx(90.0, abs=1e-3)
    assert stroke_angle(sketch, built, upper) == pytest.approx(0.0, abs=1e-3)
    assert stroke_angle(sketch, built, ~upper) == pytest.approx(180.0, abs=1e-3)
    assert np.isnan(stroke_angle(sketch, built, np.zeros((16, 16), bool)))


def test_eval_pipeline_all_views_command(train_data, tmp_path, capsys):
    out = tmp_path / "ev.json"
    main(
        [
            "eval",
            "pipeline",
            "--all-views",
            "--data",
            str(train_data),
            "--split",
            "val",
            "--limit",
            "2",
            "--json",
            str(out),
            "--quiet",
        ]
    )
    text = capsys.readouterr().out
    assert "bare scalp back" in text and "see-through side" in text and "| all | 2 |" in text
    assert "[the true hair's]" in text
    ev = json.loads(out.read_text())
    assert len(ev["rows"]) == 2 and set(ev["groups"]) >= {"all", "bucket=front"}
    row = ev["rows"][0]
    assert row["kind"] in ("traced", "hand", "partial") and 0.0 <= row["back|iou"] <= 1.0
    keys = ("front|bare_scalp", "side|see_through", "back|hem_steps", "curvature_ratio", "tip_lock")
    more = ("stroke|strands", "stroke|strands_drawn", "stroke|outside", "input|iou_drawn", "input|iou_sketch")
    more += ("stroke|true_drawn",)
    for k in (*keys, *more):
        assert k in row
    for r in ev["rows"]:  # a traced sketch's mask is the true hair's: following it scores 1
        assert 0.0 <= r["input|iou_sketch"] <= 1.0
        assert r["kind"] != "traced" or r["input|iou_sketch"] > 0.99
        assert 0.0 <= r["stroke|true_drawn"] <= 180.0


def test_eval_pipeline_update_scores_each_later_view_as_an_update_of_the_first(train_data, tmp_path, capsys):
    """--update: the style's second view is an Update of its first view's build; the first build's
    figures it reports are those the plain run gives that first view."""
    plain, upd = tmp_path / "plain.json", tmp_path / "upd.json"
    common = ["eval", "pipeline", "--all-views", "--data", str(train_data), "--split", "val", "--quiet"]
    assert main([*common, "--json", str(plain)]) == 0
    assert main([*common, "--update", "--json", str(upd)]) == 0
    text = capsys.readouterr().out
    assert "each an Update from its own sketch" in text and "first -> update" in text
    rows, ev = json.loads(plain.read_text())["rows"], json.loads(upd.read_text())
    assert ev["update"] and len(ev["rows"]) == len(rows) - 1  # every view but the style's first
    row, first = ev["rows"][0], rows[0]
    assert row["index"] == first["index"] + 1
    for k in ("front|iou", "side|see_through", "input|iou", "stroke|strands_drawn"):
        assert row[f"first|{k}"] == pytest.approx(first[k])
    assert 0.0 <= row["input|iou_drawn"] <= 1.0 and 0.0 <= row["back|iou"] <= 1.0
    assert main(["eval", "pipeline", "--data", str(train_data), "--update"]) != 0
    assert "--all-views" in capsys.readouterr().err


def test_eval_pipeline_all_views_refuses_a_bad_limit(train_data, capsys):
    assert main(["eval", "pipeline", "--all-views", "--data", str(train_data), "--limit", "0"]) != 0
    err = capsys.readouterr().err
    assert "--limit" in err and "Traceback" not in err
    assert main(["eval", "pipeline", "--data", str(train_data), "--json", "ev.json"]) != 0
    err = capsys.readouterr().err
    assert "--all-views" in err and "Traceback" not in err


def test_curl_evaluation_scores_each_variant_against_the_truth(train_data):
    from hairsketch.eval.curl import evaluate_curl, format_curl_table

    ev = evaluate_curl(train_data, {"a": "o2v_no_proj", "b": "o2v_no_proj"}, split="val", quiet=True)
    (row,) = ev["rows"]
    assert row["true"] > 0 and row["a"] > 0
    assert row["a"] == row["b"]  # same weights, same strands: the figure is deterministic
    table = format_curl_table(ev)
    assert "| **all** | 1 |" in table and "a 0 of 1, b 0 of 1" in table  # a tie is nobody's match


def test_eval_curl_refuses_a_count_below_one(capsys, tmp_path):
    from hairsketch.cli import main

    assert main(["eval", "curl", "--data", str(tmp_path), "--styles", "0"]) == 2
    assert "--styles must be at least 1, got 0" in capsys.readouterr().err
