import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from hairsketch.cli import main
from hairsketch.models.inference import load_generator, weights_info
from hairsketch.models.s2onet import WeightsError
from hairsketch.training.data import batch, flip_x, load_split
from hairsketch.training.loop import TrainConfig, TrainError, export_weights, read_checkpoint, train
from hairsketch.training.tasks import make_task

ROOT = Path(__file__).resolve().parents[1]


def _cfg(**kw):
    base = dict(preset="tiny", steps=20, batch_size=4, lr=1e-3, log_every=5, val_every=10, checkpoint_every=5)
    return TrainConfig(**{**base, **kw})


@pytest.mark.parametrize("network", ["s2o", "o2v"])
def test_twenty_steps_lower_the_loss(train_data, tmp_path, network):
    # the warm-up phase: the per-pixel (per-cell) L2 alone, deterministic batches
    h = train(_cfg(network=network, warmup=1.0, late_from=1.0), train_data, tmp_path / "run", quiet=True)
    losses = [r["loss_g"] for r in h["log"]]
    assert len(losses) == 4 and all(np.isfinite(losses))
    assert losses[-1] < 0.8 * losses[0]
    assert (tmp_path / "run" / "curves.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "network,variant", [("s2o", "full"), ("s2o", "random"), ("o2v", "full"), ("o2v", "2d")]
)
def test_full_objective_runs_with_critic(train_data, tmp_path, network, variant):
    h = train(
        _cfg(network=network, variant=variant, steps=6, late_from=0.5), train_data, tmp_path, quiet=True
    )
    assert all(np.isfinite([r["loss_g"] for r in h["log"]] + [r["loss_c"] for r in h["log"]]))
    assert any(r["loss_c"] != 0 for r in h["log"])  # the critic was trained
    assert h["val"] and set(h["val"][-1]) >= {"step", "mse", "angle"}


def test_resume_continues_exactly(train_data, tmp_path):
    cfg = _cfg(network="s2o", steps=8, warmup=0.5)
    train(cfg, train_data, tmp_path / "straight", quiet=True)
    train(cfg, train_data, tmp_path / "split", quiet=True, stop_after=5)
    assert read_checkpoint(tmp_path / "split" / "checkpoint.pt")["step"] == 5
    train(cfg, train_data, tmp_path / "split", quiet=True)
    a = read_checkpoint(tmp_path / "straight" / "checkpoint.pt")
    b = read_checkpoint(tmp_path / "split" / "checkpoint.pt")
    assert b["step"] == 8
    for k, v in a["generator"].items():
        assert torch.equal(v, b["generator"][k]), k
    assert [r["loss_g"] for r in a["history"]["log"]] == [r["loss_g"] for r in b["history"]["log"]]


def test_checkpoint_of_another_run_is_refused(train_data, tmp_path):
    train(_cfg(network="s2o", steps=2), train_data, tmp_path, quiet=True)
    with pytest.raises(TrainError, match="different run"):
        train(_cfg(network="s2o", steps=3), train_data, tmp_path, quiet=True)
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(TrainError, match="not a readable checkpoint"):
        train(_cfg(network="s2o", steps=2), train_data, tmp_path, quiet=True)


def test_branch_goes_on_from_another_runs_step(train_data, tmp_path):
    parent = _cfg(network="o2v", steps=4, warmup=1.0, late_from=1.0, variant="no_proj")
    train(parent, train_data, tmp_path / "parent", quiet=True)
    ck = tmp_path / "parent" / "checkpoint.pt"
    whole = _cfg(network="o2v", steps=8, warmup=1.0, late_from=0.5, variant="no_proj")
    train(whole, train_data, tmp_path / "whole", quiet=True)
    # a branch with the ablation's own settings is the uninterrupted run
    h = train(whole, train_data, tmp_path / "same", quiet=True, branch_from=ck)
    a = read_checkpoint(tmp_path / "whole" / "checkpoint.pt")["generator"]
    b = read_checkpoint(tmp_path / "same" / "checkpoint.pt")["generator"]
    assert all(torch.equal(v, b[k]) for k, v in a.items())
    assert h["branched_from"]["step"] == 4 and h["branched_from"]["config"]["steps"] == 4
    assert [r["step"] for r in h["log"]] == [4, 5, 8]  # the parent's first half, then the branch's
    # the full objective from the same first half: the projection terms change the second half
    full = _cfg(network="o2v", steps=8, warmup=1.0, late_from=0.5, weights={"paper_sums": 1.0})
    train(full, train_data, tmp_path / "full", quiet=True, branch_from=ck)
    c = read_checkpoint(tmp_path / "full" / "checkpoint.pt")
    assert c["step"] == 8 and not all(torch.equal(v, c["generator"][k]) for k, v in a.items())
    with pytest.raises(TrainError, match="network"):
        train(_cfg(network="s2o", steps=8), train_data, tmp_path / "s2o", quiet=True, branch_from=ck)
    with pytest.raises(TrainError, match="not before"):
        train(parent, train_data, tmp_path / "late", quiet=True, branch_from=ck)


def test_paper_sums_weigh_a_visible_pixel_ten_cells():
    # one visible voxel, at the paper's resolution, off by d in (x, y): the L2 warm-up
    # term is |d|^2 / cells, L_proj1 gamma / iota = 10 times it (the Laplacian left out)
    from hairsketch.training.tasks import PAPER_CELLS, _projection_terms

    task = make_task("o2v", "paper", "full", paper_sums=1.0, epsilon=0.0)
    real = torch.zeros(1, 3, 96, 128, 128)
    real[0, 0, 50, 60, 70] = 1.0
    fake = real.clone()
    fake[0, 0, 50, 60, 70], fake[0, 1, 50, 60, 70] = 0.8, 0.6
    ori = torch.zeros(1, 2, 128, 128)
    ori[0, 0, 60, 70] = 1.0
    t = {"real": real, "orientation": ori, "sketch": torch.zeros(1, 2, 128, 128)}
    from hairsketch.models.o2v_losses import visible_index

    t["index"], t["valid"] = visible_index(real)
    l2 = (fake - real).square().sum(1).mean()
    late = _projection_terms(task, fake, t)
    assert l2.item() == pytest.approx(0.4 / PAPER_CELLS)
    assert late.item() == pytest.approx(10 * l2.item(), rel=1e-4)
    raw = _projection_terms(make_task("o2v", "paper", "full", epsilon=0.0), fake, t)
    assert raw.item() == pytest.approx(0.1 * 0.4, rel=1e-4)  # gamma times the per-pixel mean


def test_bad_settings_are_clear_errors():
    with pytest.raises(ValueError, match="unknown variant"):
        TrainConfig(network="s2o", variant="bogus")
    with pytest.raises(ValueError, match="unknown network"):
        TrainConfig(network="v3")
    with pytest.raises(ValueError, match="unknown loss weight zeta"):
        make_task("o2v", "tiny", zeta=1.0)
    with pytest.raises(TrainError, match="positive"):
        TrainConfig(steps=0)


def test_flip_mirrors_vectors_and_batches_are_float32(train_data):
    a = load_split(train_data, "train", ("orientation", "field", "mask"), limit=2)
    o = a["orientation"][0].astype(np.float32)
    f = flip_x("orientation", o)
    assert np.array_equal(f[0], -o[0][:, ::-1]) and np.array_equal(f[1], o[1][:, ::-1])
    m = flip_x("mask", a["mask"][0])
    assert np.array_equal(m, a["mask"][0][:, ::-1])
    b = batch(a, np.array([0, 1]), ("orientation", "field"), np.array([True, False]))
    assert b["field"].dtype == np.float32 and b["field"].shape[0] == 2
    assert np.array_equal(b["field"][0], flip_x("field", a["field"][0]).astype(np.float32))


def test_exported_weights_load_and_refuse_bad_files(train_data, tmp_path):
    train(_cfg(network="s2o", steps=2), train_data, tmp_path / "run", quiet=True)
    meta = export_weights(tmp_path / "run" / "checkpoint.pt", tmp_path / "w" / "s2o_tiny.pt", {"note": 1})
    assert meta["steps"] == 2 and meta["train_config"]["preset"] == "tiny"
    info = weights_info(tmp_path / "w" / "s2o_tiny.pt")
    assert info["metrics"] == {"note": 1}
    g = load_generator(tmp_path / "w" / "s2o_tiny.pt")
    ck = read_checkpoint(tmp_path / "run" / "checkpoint.pt")["generator"]
    for k, v in g.state_dict().items():
        assert torch.allclose(v, ck[k].half().float()), k
    with pytest.raises(WeightsError, match="no weights file"):
        load_generator(tmp_path / "w" / "missing.pt")
    (tmp_path / "w" / "s2o_tiny.json").write_text("{")
    with pytest.raises(WeightsError, match="sidecar"):
        weights_info(tmp_path / "w" / "s2o_tiny.pt")


def test_data_parallel_with_gloo_on_two_processes(train_data, tmp_path):
    script = tmp_path / "ddp_probe.py"
    script.write_text(
        "import sys, torch, torch.distributed as dist\n"
        "from hairsketch.training import loop\n"
        "from hairsketch.training.loop import TrainConfig\n"
        "seen = []\n"
        "real_avg = loop._average_grads\n"
        "def spy(model, world):\n"
        "    real_avg(model, world)\n"
        "    seen.append(world)\n"
        "loop._average_grads = spy\n"
        "cfg = TrainConfig(network='s2o', preset='tiny', steps=4, batch_size=2, lr=1e-3, warmup=0.5,\n"
        "                  log_every=2, val_every=4, checkpoint_every=2, threads=1)\n"
        "_, gen, _ = loop.train_models(cfg, sys.argv[1], sys.argv[2], quiet=True)\n"
        "flat = torch.cat([p.detach().flatten() for p in gen.parameters()])\n"
        "gathered = [torch.zeros_like(flat) for _ in range(dist.get_world_size())]\n"
        "dist.all_gather(gathered, flat)\n"
        "assert all(torch.equal(gathered[0], g) for g in gathered), 'ranks diverged'\n"
        "assert set(seen) == {2}, seen\n"
        # one write per rank, so the two ranks' lines cannot interleave in the pipe
        "sys.stdout.write(f'rank {dist.get_rank()} ok {len(seen)}\\n'); sys.stdout.flush()\n"
        "loop.finish_distributed()\n"
        # skip interpreter finalization: gloo's work objects freed there can abort a
        # finished process ("terminate called without an active exception"; pytorch#179291)
        "import os; sys.stdout.flush(); os._exit(0)\n"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2"]
    cmd += [str(script), str(train_data), str(tmp_path / "run")]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    assert r.stdout.count(" ok ") == 2
    ck = read_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert ck["step"] == 4


def test_train_command(train_data, tmp_path, capsys):
    out = tmp_path / "cli"
    w = tmp_path / "w.pt"
    args = ["train", "s2o", "--data", str(train_data), "--out", str(out), "--preset", "tiny", "--steps", "3"]
    assert main([*args, "--val-every", "3", "--export", str(w)]) == 0
    printed = capsys.readouterr().out
    assert "3 steps" in printed and "validation mse" in printed
    assert json.loads(w.with_suffix(".json").read_text())["steps"] == 3
    part = ["train", "s2o", "--data", str(train_data), "--preset", "tiny", "--steps", "6"]
    assert main([*part, "--out", str(tmp_path / "part"), "--stop-after", "2"]) == 0
    assert read_checkpoint(tmp_path / "part" / "checkpoint.pt")["step"] == 2
    branch = ["--out", str(tmp_path / "branch"), "--branch-from", str(tmp_path / "part" / "checkpoint.pt")]
    assert main([*part, *branch]) == 0
    assert read_checkpoint(tmp_path / "branch" / "checkpoint.pt")["history"]["branched_from"]["step"] == 2
    capsys.readouterr()
    assert main([*args, "--weight", "alpha"]) == 2
    assert "expected NAME=NUMBER" in capsys.readouterr().err
    assert main(["train", "s2o", "--data", str(tmp_path / "nowhere"), "--preset", "tiny"]) == 2


def test_eval_tables_score_every_method(train_data):
    from hairsketch.eval.models import evaluate_o2v, evaluate_s2o, format_models_table
    from hairsketch.models.o2vnet import O2VConfig, O2VGenerator
    from hairsketch.models.s2onet import S2OConfig, S2OGenerator

    # the networks at the data's real sizes (cpu preset), random weights: the numbers are poor, the table real
    torch.manual_seed(0)
    nets = {
        "S2ONet": S2OGenerator(S2OConfig.cpu()).eval(),
        "S2ONet residual": S2OGenerator(S2OConfig.cpu().with_residual()).eval(),
    }
    s2o = evaluate_s2o(train_data, nets, split="val", quiet=True)
    assert s2o["_samples"]["samples"] == 2 and s2o["_samples"]["styles"] == 1
    assert sum(s2o["_samples"]["kinds"].values()) == 2
    lap = s2o["Laplacian diffusion"]
    assert 0 < lap["mse"] < s2o["S2ONet"]["mse"] and lap["angle"] < 45
    # an untrained residual network is the diffusion; at stroke pixels the diffusion is the stroke
    assert abs(s2o["S2ONet residual"]["mse"] - lap["mse"]) < 1e-6
    assert (
        abs(s2o["copy the strokes"]["stroke_mse"] - lap["stroke_mse"]) < 1e-4
    )  # float16 strokes, renormalized
    assert s2o["copy the strokes"]["mse"] > lap["mse"]
    assert set(lap["by_kind"]) == set(s2o["_samples"]["kinds"])
    o2v = evaluate_o2v(train_data, {"O2VNet": O2VGenerator(O2VConfig.cpu()).eval()}, split="val", quiet=True)
    assert 0 <= o2v["O2VNet"]["iou"] <= 1 and o2v["O2VNet"]["angle"] > 0
    table = format_models_table(s2o, o2v, {"S2ONet": 0.01, "O2VNet": 0.1})
    assert "Laplacian diffusion" in table and "/Lap" in table and "IoU" in table and "10.0 ms" in table
