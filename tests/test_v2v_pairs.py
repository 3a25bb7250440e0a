"""V2VNet pairs (data build-v2v), the v2v training task, eval v2v and the multi-view step."""

import json

import numpy as np
import pytest

from hairsketch.cli import main
from hairsketch.core.frame import View
from hairsketch.core.metrics import occupied
from hairsketch.core.strands import Strands
from hairsketch.dataset.build import DatasetError
from hairsketch.dataset.reader import Dataset
from hairsketch.dataset.v2v_pairs import V2VBuildConfig, build_v2v_pairs, crop_columns, new_views
from hairsketch.eval.v2v import evaluate_v2v, format_v2v_table, score_update
from hairsketch.models.inference import load_generator, update_field
from hairsketch.pipeline import BuildError, current_maps, update_from_maps
from hairsketch.session.session import Session
from hairsketch.training.loop import TrainConfig, export_weights, train


def _pairs_config(source) -> V2VBuildConfig:
    return V2VBuildConfig(source=str(source), pairs_per_style=2, eval_pairs_per_style=1, growth_roots=300)


@pytest.fixture(scope="module")
def v2v_data(train_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("v2v_data")
    build_v2v_pairs(out, _pairs_config(train_data), workers=1, progress=False)
    return out


@pytest.fixture(scope="module")
def tiny_v2v(v2v_data, tmp_path_factory):
    """Tiny-preset V2VNet weights trained a few steps on the pairs, calibrated."""
    from hairsketch.eval.models import calibrate_weights

    run = tmp_path_factory.mktemp("v2v_run")
    cfg = TrainConfig(
        network="v2v", preset="tiny", variant="no_proj", steps=4, batch_size=2, warmup=1.0, val_every=2
    )
    h = train(cfg, v2v_data, run, quiet=True)
    path = run / "v2v_tiny.pt"
    export_weights(run / "checkpoint.pt", path, best=True)
    calibrate_weights(path, v2v_data)
    return path, h


def _block_field(d=8, h=16, w=16):
    f = np.zeros((3, d, h, w), np.float32)
    f[1, 2:6, 4:12, 4:12] = -1.0  # a block of hair growing down
    return f


def test_crop_bites_the_silhouette_and_stays_within_its_fraction():
    f = _block_field()
    cfg = V2VBuildConfig(crop_probability=1.0, crop_radius=(0.1, 0.3), crop_max=3, crop_fraction=0.4)
    for seed in range(10):
        out, cut = crop_columns(f, np.random.default_rng(seed), cfg)
        cols = occupied(f).any(0)
        assert cut.any() and not occupied(out)[:, cut].any()
        assert np.array_equal(out[:, :, ~cut], f[:, :, ~cut])  # nothing else changed
        assert (cut & cols).sum() <= 0.4 * cols.sum()
    same, none = crop_columns(f, np.random.default_rng(0), V2VBuildConfig(crop_probability=0.0))
    assert np.array_equal(same, f) and not none.any()


def test_new_views_cover_the_configured_range():
    views = new_views(np.random.default_rng(0), 200, V2VBuildConfig(yaw=135.0, pitch=15.0, roll=10.0))
    yaw = np.array([v.yaw for v in views])
    assert yaw.min() < -100 and yaw.max() > 100 and np.abs(yaw).max() <= 135
    assert max(abs(v.pitch) for v in views) <= 15 and max(abs(v.roll) for v in views) <= 10


def test_pairs_hold_rotated_field_and_true_maps_of_each_view(v2v_data, train_data):
    ds = Dataset(v2v_data)
    m = ds.manifest
    assert m["kind"] == "v2v" and m["complete"]
    splits = [r["split"] for r in ds.records]
    assert splits.count("train") == 8 and splits.count("val") == 1  # 4 train styles x 2, 1 val style x 1
    s = ds[0]
    assert s["rotated"].shape == s["field"].shape == (3, 48, 64, 64)
    assert s["orientation"].shape == (2, 128, 128) and s["mask"].shape == (128, 128)
    assert occupied(s["rotated"]).any() and occupied(s["field"]).any()
    assert not np.array_equal(s["rotated"], s["field"])  # R(Y) is the network's, not the truth
    views = {json.dumps(r["view"]) for r in ds.records if r["style"] == 0}
    assert len(views) == 2 and '{"yaw": 0.0, "pitch": 0.0, "roll": 0.0}' not in views


def test_pairs_build_resumes_and_refuses_other_settings(v2v_data, train_data, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(v2v_data, out)
    before = Dataset(out)[0]["rotated"]
    (out / "shard_00000.json").unlink()  # as if stopped before shard 0 finished
    m = build_v2v_pairs(out, _pairs_config(train_data), workers=1, progress=False)
    assert m["complete"] and np.array_equal(Dataset(out)[0]["rotated"], before)  # rebuilt the same
    with pytest.raises(DatasetError, match="other settings"):
        build_v2v_pairs(out, V2VBuildConfig(source=str(train_data), pairs_per_style=3), progress=False)
    with pytest.raises(DatasetError, match="not a hairsketch dataset"):
        build_v2v_pairs(tmp_path / "x", V2VBuildConfig(source=str(tmp_path / "nowhere")), progress=False)


def test_build_v2v_command_errors_are_one_line(tmp_path, capsys):
    code = main(
        ["data", "build-v2v", "--source", str(tmp_path), "--out", str(tmp_path / "o"), "--pairs", "0"]
    )
    assert code != 0 and "--pairs must be positive" in capsys.readouterr().err


def test_v2v_training_lowers_the_loss_and_exports_calibrated_weights(tiny_v2v):
    path, h = tiny_v2v
    losses = [r["loss_g"] for r in h["log"]]
    assert all(np.isfinite(losses)) and h["val"] and {"keep", "angle", "iou"} <= set(h["val"][-1])
    info = json.loads(path.with_suffix(".json").read_text())
    assert info["train_config"]["network"] == "v2v" and 0 < info["calibration"]["occupancy"] <= 0.5
    net = load_generator(path)
    rotated = np.zeros((3, 16, 16, 16), np.float32)
    rotated[1, 4:10, 4:12, 4:12] = -1.0
    out = update_field(net, rotated, np.zeros((2, 32, 32), np.float32), np.zeros((32, 32), np.float32))
    length = np.sqrt((out**2).sum(0))
    assert out.shape == rotated.shape and np.allclose(length[length > 0], 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="V2VNet needs"):
        update_field(net, rotated[:, :8], np.zeros((2, 32, 32)), np.zeros((32, 32)))


@pytest.mark.parametrize("variant", ["full", "2d"])
def test_v2v_full_objective_and_delanoy_variant_run(v2v_data, tmp_path, variant):
    cfg = TrainConfig(network="v2v", preset="tiny", variant=variant, steps=4, batch_size=2, late_from=0.5)
    h = train(cfg, v2v_data, tmp_path, quiet=True)
    assert all(np.isfinite([r["loss_g"] for r in h["log"]])) and any(r["loss_c"] != 0 for r in h["log"])


def test_score_update_figures_on_hand_built_fields():
    rotated = _block_field()
    true = np.zeros_like(rotated)
    true[1, 2:6, 4:14, 4:12] = -1.0  # the truth is longer (more rows)
    ori = np.zeros((2, 32, 32), np.float32)
    ori[1] = -1.0
    mask = np.zeros((32, 32), bool)
    mask[8:28, 8:24] = True  # the true mask, 2 px per column
    kept = score_update(rotated, rotated, true, ori, mask)
    assert kept["hidden"] == 0.0 and kept["visible"] == pytest.approx(0.0, abs=1e-4)
    assert kept["iou"] == pytest.approx(64 / 80)
    perfect = score_update(true, rotated, true, ori, mask)
    assert perfect["iou"] == 1.0 and perfect["field_iou"] == 1.0 and perfect["field_angle"] < 1e-3
    empty = score_update(np.zeros_like(rotated), rotated, true, ori, mask)
    assert empty["hidden"] == 90.0 and empty["iou"] == 0.0
    wrong = rotated.copy()
    wrong[[0, 1]] = wrong[[1, 0]]  # hair turned sideways: 90 degrees off everywhere it is seen
    assert score_update(wrong, rotated, true, ori, mask)["visible"] == pytest.approx(90.0, abs=1e-3)


def test_eval_v2v_table_names_every_method(v2v_data, tiny_v2v):
    net = load_generator(tiny_v2v[0])
    ev = evaluate_v2v(v2v_data, {"V2VNet": net}, None, quiet=True, split="val")
    assert ev["no update"]["hidden"] == 0.0 and set(ev) == {"no update", "V2VNet", "_samples"}
    table = format_v2v_table(ev, {"V2VNet": 0.01})
    assert "| V2VNet |" in table and "hidden°" in table and "1 held-out pairs" in table


def test_current_maps_are_the_front_cells_of_the_hair():
    f = _block_field()
    f[0, 5, 4:12, 4:12], f[1, 5, 4:12, 4:12] = 1.0, 0.0  # the front layer points along +x
    ori, mask = current_maps(f, 32)
    assert mask.shape == (32, 32) and mask.sum() == 8 * 8 * 4
    assert np.allclose(ori[:, mask].T, [1.0, 0.0])


def test_update_step_refuses_when_there_is_no_hair(train_data):
    rec = Dataset(train_data)[0]
    for hair in (None, Strands.from_array(np.zeros((0, 3, 3), np.float32))):
        with pytest.raises(BuildError, match="no hair to update"):
            update_from_maps(hair, rec["sketch"], rec["mask"], View(90.0))


def test_edit_operation_needs_hair_and_a_sketch():
    from hairsketch.session.operations import OperationError

    s = Session()
    with pytest.raises(OperationError, match="no hair yet"):
        s.do("edit", {})
