"""The residual S2ONet: diffusion in, a correction out, the strokes copied at stroke pixels."""

import numpy as np
import pytest
import torch

from hairsketch.models.inference import sketch_to_orientation
from hairsketch.models.laplace import diffuse_strokes
from hairsketch.models.s2onet import S2OConfig, S2OGenerator
from hairsketch.training.data import diffusion_cache, load_split
from hairsketch.training.loop import TrainConfig, TrainError, export_weights, read_checkpoint, train


def _sample(size=32, seed=0):
    """A round mask with a few curved strokes (unit vectors) on it: sketch (2, S, S), mask (S, S)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:size, :size]
    mask = (yy - size / 2) ** 2 + (xx - size / 2) ** 2 < (size * 0.4) ** 2
    sketch = np.zeros((2, size, size), np.float32)
    for _ in range(4):
        y0, x0 = rng.integers(size // 4, 3 * size // 4, 2)
        for t in range(10):
            a = 0.3 * t + rng.random()
            y, x = int(y0 + t * np.sin(a) * 0.8), int(x0 + t * np.cos(a) * 0.8)
            if 0 <= y < size and 0 <= x < size and mask[y, x]:
                sketch[:, y, x] = np.cos(a), np.sin(a)
    return sketch, mask


def _trained_like(cfg):
    """A residual generator with random (not zero) weights everywhere, head included."""
    torch.manual_seed(1)
    g = S2OGenerator(cfg)
    with torch.no_grad():
        g.head.weight.normal_(0, 0.3)
        g.head.bias.normal_(0, 0.3)
    return g.eval()


def test_residual_reproduces_its_strokes_exactly_at_stroke_pixels():
    cfg = S2OConfig.tiny().with_residual()
    g = _trained_like(cfg)
    sketch, mask = _sample()
    x = np.concatenate([sketch, mask[None].astype(np.float32), diffuse_strokes(sketch, mask)])[None]
    with torch.inference_mode():
        out = g(torch.from_numpy(x))[0].numpy()
    on = mask & (np.abs(sketch).sum(0) > 0)
    assert on.sum() > 10
    assert np.array_equal(out[:, on], sketch[:, on])  # bit for bit, not close
    assert np.abs(out[:, ~on & mask] - x[0, 3:5][:, ~on & mask]).max() > 0.01  # a correction elsewhere
    assert not out[:, ~mask].any()
    # and through the product's call, which diffuses the strokes itself
    dense = sketch_to_orientation(g, sketch, mask)
    assert np.allclose(dense[:, on], sketch[:, on], atol=1e-6)


def test_untrained_residual_network_is_the_diffusion():
    g = S2OGenerator(S2OConfig.tiny().with_residual()).eval()
    sketch, mask = _sample(seed=3)
    diff = diffuse_strokes(sketch, mask)
    assert np.allclose(sketch_to_orientation(g, sketch, mask)[:, mask], diff[:, mask], atol=1e-6)


def test_residual_config_needs_the_diffusion_channels():
    with pytest.raises(ValueError, match="5 input channels"):
        S2OConfig(residual=True)
    g = S2OGenerator(S2OConfig.tiny().with_residual())
    with pytest.raises(ValueError, match=r"expected \(B, 5"):
        g(torch.zeros(1, 3, 32, 32))


def test_diffusion_cache_is_computed_once_and_reused(train_data, tmp_path):
    arrays = load_split(train_data, "train", ("sketch", "sketch_mask"))
    a = diffusion_cache(arrays, train_data, "train", "sketch", "sketch_mask")
    files = sorted((train_data / "derived").glob("diffusion-train-*"))
    assert len(files) == 2 and a.dtype == np.float16
    i = 0
    want = diffuse_strokes(arrays["sketch"][i].astype(np.float32), arrays["sketch_mask"][i])
    assert np.allclose(a[i], want, atol=1e-3)
    mtime = files[0].stat().st_mtime_ns
    b = diffusion_cache(arrays, train_data, "train", "sketch", "sketch_mask")
    assert np.array_equal(a, b) and files[0].stat().st_mtime_ns == mtime
    # other samples under the same count are not served the stale file
    shuffled = {k: v[::-1].copy() for k, v in arrays.items()}
    c = diffusion_cache(shuffled, train_data, "train", "sketch", "sketch_mask")
    assert np.allclose(c, a[::-1], atol=1e-3)


def _cfg(**kw):
    base = dict(
        preset="tiny",
        network="s2o",
        steps=12,
        batch_size=4,
        lr=1e-3,
        log_every=4,
        val_every=6,
        checkpoint_every=6,
        warmup=1.0,
    )
    return TrainConfig(**{**base, **kw})


def test_residual_training_lowers_the_loss_and_starts_at_the_diffusion(train_data, tmp_path):
    h = train(_cfg(variant="residual"), train_data, tmp_path / "run", quiet=True)
    losses = [r["loss_g"] for r in h["log"]]
    assert len(losses) == 3 and all(np.isfinite(losses)) and losses[-1] < losses[0]
    meta = export_weights(tmp_path / "run" / "checkpoint.pt", tmp_path / "w.pt", data=train_data)
    # the sidecar says which views the weights saw (the tiny dataset's: v2's defaults, all round)
    assert meta["data"]["dataset_version"] == 2 and meta["data"]["views"]["yaw"] == 180.0
    from hairsketch.models.inference import trained_views

    assert trained_views(tmp_path / "w.pt")["yaw"] == 180.0
    # fine-tuning starts from exported weights; a mismatching file is a clear error
    h2 = train(
        _cfg(variant="residual", steps=2, init_from=str(tmp_path / "w.pt")),
        train_data,
        tmp_path / "ft",
        quiet=True,
    )
    assert h2["init_from"].endswith("w.pt")
    start = read_checkpoint(tmp_path / "run" / "checkpoint.pt")["generator"]["head.weight"]
    assert start.abs().sum() > 0
    with pytest.raises(TrainError, match="--init: .*do not fit"):
        train(
            _cfg(variant="full", init_from=str(tmp_path / "w.pt")), train_data, tmp_path / "bad", quiet=True
        )


def test_view_outside_the_trained_views_is_named(tmp_path, monkeypatch):
    import json
    import shutil

    from hairsketch.app.sketch_checks import sketch_warnings
    from hairsketch.core.frame import View
    from hairsketch.core.sketch import Sketch
    from hairsketch.models import inference
    from hairsketch.models.inference import WEIGHTS_DIR, trained_views, view_note

    # weights whose sidecar names no data were trained on dataset v1's views
    for name in ("a", "b"):
        shutil.copy(WEIGHTS_DIR / "o2v_2d.pt", tmp_path / f"{name}.pt")
        info = json.loads((WEIGHTS_DIR / "o2v_2d.json").read_text())
        info.pop("data", None)
        if name == "b":
            info["data"] = {"dataset_version": 2, "views": {"yaw": 180.0, "pitch": 15.0, "roll": 15.0}}
        (tmp_path / f"{name}.json").write_text(json.dumps(info))
    a, b = str(tmp_path / "a.pt"), str(tmp_path / "b.pt")
    assert trained_views(a) == {"yaw": 30.0, "pitch": 15.0, "roll": 15.0}
    assert view_note(View(20, 10, -5), [a]) is None
    note = view_note(View(90, 0, 0), [a])
    assert "yaw 90°" in note and "±30°" in note
    assert view_note(View(-150, 0, 0), [a]) is not None  # the back, whichever way round
    assert view_note(View(180, 0, 0), [b]) is None  # all round
    assert "pitch 40°" in view_note(View(180, 40, 0), [b])
    assert view_note(View(90, 0, 0), [str(tmp_path / "missing.pt")]) is None
    # the app's panel says it once the user has drawn something (the default names, v1 sidecars)
    for name in (inference.DEFAULTS["s2o"], inference.DEFAULTS["o2v"]):
        shutil.copy(tmp_path / "a.pt", tmp_path / f"{name}.pt")
        shutil.copy(tmp_path / "a.json", tmp_path / f"{name}.json")
    monkeypatch.setattr(inference, "WEIGHTS_DIR", tmp_path)
    drawn = Sketch((128, 128), View(120, 0, 0), ([(10, 10), (100, 10), (100, 100)],), ([(50, 20), (50, 80)],))
    assert any("outside the views" in n for n in sketch_warnings(drawn))
    assert not sketch_warnings(Sketch((128, 128), View(120, 0, 0)))
    assert not any(
        "outside the views" in n
        for n in sketch_warnings(
            Sketch((128, 128), View(10, 0, 0), ([(10, 10), (100, 10), (100, 100)],), ([(50, 20), (50, 80)],))
        )
    )


def test_build_says_when_the_view_is_outside_the_networks_training(tmp_path, capsys):
    from hairsketch.cli import main
    from hairsketch.core.frame import View
    from hairsketch.core.sketch import Sketch

    sketch = Sketch(
        (128, 128), View(150, 0, 0), ([(30, 20), (100, 20), (110, 90), (20, 90)],), ([(60, 25), (62, 85)],)
    )
    sketch.save(tmp_path / "back.json")
    # the v1 networks saw the front +-30 degrees only
    args = ["build", str(tmp_path / "back.json"), "-o", str(tmp_path / "a.obj"), "--roots", "300"]
    assert main([*args, "--s2o", "s2o_v1", "--o2v", "o2v_no_proj"]) in (0, None)
    err = capsys.readouterr().err
    assert "note: this view (yaw 150°) lies outside" in err
    # the shipped v2 networks were trained all round
    assert main(args) in (0, None)
    assert "lies outside" not in capsys.readouterr().err
