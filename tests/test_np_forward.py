"""Inference without torch: the numpy twins of S2ONet and O2VNet, the restricted weights reader
and the backend choice (hairsketch.models.np_forward, np_weights, inference)."""

import os
import pickle
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, IMAGE_SIZE
from hairsketch.core.sketch import Sketch
from hairsketch.models import inference
from hairsketch.models.config import O2VConfig, S2OConfig, WeightsError
from hairsketch.models.inference import WEIGHTS_DIR, load_generator, s2o_input, using_backend
from hairsketch.models.np_forward import NpO2V, NpS2O, conv, conv_transpose
from hairsketch.models.np_weights import read_state_dict
from hairsketch.models.o2vnet import O2VGenerator
from hairsketch.models.s2onet import S2OGenerator, save_weights

ROOT = Path(__file__).resolve().parents[1]
SKETCH = ROOT / "samples" / "sketches" / "front_bob.json"
TOL = 1e-4


def _torch(model, x):
    with torch.inference_mode():
        return model(torch.from_numpy(x)[None])[0].numpy()


@pytest.fixture(scope="module")
def real_maps():
    """front_bob.json rasterized, its S2ONet input (residual, diffusion included) and bust depth."""
    sketch = Sketch.load(SKETCH)
    sketch_map, mask = sketch.rasterize(IMAGE_SIZE)
    depth = Bust.default().depth_map(sketch.view, IMAGE_SIZE, FULL)
    return sketch_map, mask, depth


def test_shipped_networks_match_torch_on_a_real_sketch(real_maps):
    sketch_map, mask, depth = real_maps
    t_s2o, t_o2v = (load_generator(n, backend="torch") for n in ("s2o", "o2v"))
    n_s2o, n_o2v = (load_generator(n, backend="numpy") for n in ("s2o", "o2v"))
    assert isinstance(n_s2o, NpS2O) and isinstance(n_o2v, NpO2V) and n_s2o.config == t_s2o.config
    assert n_o2v.occupancy == t_o2v.occupancy != 0.5  # the calibrated threshold of the sidecar
    x = s2o_input(t_s2o, sketch_map, mask)
    ori_t, ori_n = _torch(t_s2o, x), n_s2o(x)
    assert np.abs(ori_t).max() > 0.5 and np.abs(ori_t - ori_n).max() < TOL
    y = np.concatenate([ori_t, depth[None]]).astype(np.float32)
    fld_t, fld_n = _torch(t_o2v, y), n_o2v(y)
    assert fld_n.shape == fld_t.shape == (3, 48, 64, 64)
    assert np.abs(fld_t).max() > 0.5 and np.abs(fld_t - fld_n).max() < TOL
    # and through the product's calls
    with using_backend("numpy"):
        a = inference.sketch_to_orientation(load_generator("s2o"), sketch_map, mask)
    b = inference.sketch_to_orientation(t_s2o, sketch_map, mask)
    assert np.abs(a - b).max() < TOL


def _randomized(model, seed):
    """Every parameter random (the zero-init head and the norms' affine too)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.4)
    return model.eval()


@pytest.mark.parametrize("residual", [True, False])
def test_random_tiny_s2onet_matches_torch(tmp_path, residual):
    cfg = S2OConfig.tiny().with_residual() if residual else S2OConfig.tiny()
    model = _randomized(S2OGenerator(cfg), 1)
    save_weights(model, tmp_path / "w.pt")
    net = NpS2O(cfg, read_state_dict(tmp_path / "w.pt"))
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (cfg.in_channels, 32, 32)).astype(np.float32)
    x[2] = rng.random((32, 32)) > 0.3
    x[:2] *= rng.random((32, 32)) > 0.8
    # saved as float32 here: the numpy net reads the same values torch holds
    assert np.abs(_torch(model, x) - net(x)).max() < TOL


@pytest.mark.parametrize("unet", [True, False])
def test_random_tiny_o2vnet_matches_torch(tmp_path, unet):
    cfg = replace(O2VConfig.tiny(), unet=unet)
    model = _randomized(O2VGenerator(cfg), 3)
    save_weights(model, tmp_path / "w.pt")
    net = NpO2V(cfg, read_state_dict(tmp_path / "w.pt"))
    x = np.random.default_rng(4).uniform(-1, 1, (3, 32, 32)).astype(np.float32)
    out_t, out_n = _torch(model, x), net(x)
    assert out_n.shape == (3, 16, 16, 16)
    assert np.abs(out_t).max() > 0.3 and np.abs(out_t - out_n).max() < TOL


@pytest.mark.parametrize("nd", [1, 2, 3])
@pytest.mark.parametrize("stride,pad,k", [(1, 1, 3), (2, 1, 4), (1, 0, 1), (2, 0, 3)])
def test_conv_ops_match_torch(nd, stride, pad, k):
    rng = np.random.default_rng(nd * 10 + k)
    x = rng.standard_normal((5, *[9] * nd)).astype(np.float32)
    for c_out in (2, 7):  # fewer and more outputs than inputs: both conv paths
        w = rng.standard_normal((c_out, 5, *[k] * nd)).astype(np.float32)
        b = rng.standard_normal(c_out).astype(np.float32)
        f = getattr(torch.nn.functional, f"conv{nd}d")
        ref = f(torch.from_numpy(x)[None], torch.from_numpy(w), torch.from_numpy(b), stride, pad)[0]
        assert np.abs(conv(x, w, b, stride, pad) - ref.numpy()).max() < 1e-4
        wt = np.ascontiguousarray(w.swapaxes(0, 1))  # (Cin, Cout, *K)
        ft = getattr(torch.nn.functional, f"conv_transpose{nd}d")
        ref = ft(torch.from_numpy(x)[None], torch.from_numpy(wt), torch.from_numpy(b), stride, pad)[0]
        assert np.abs(conv_transpose(x, wt, b, stride, pad) - ref.numpy()).max() < 1e-4


def test_reader_reads_what_torch_reads():
    path = WEIGHTS_DIR / "o2v_v2.pt"
    ours, theirs = read_state_dict(path), torch.load(path, weights_only=True)
    assert list(ours) == list(theirs)
    assert all(np.array_equal(ours[k], v.float().numpy()) for k, v in theirs.items())


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def _zip_with(tmp_path, pkl: bytes) -> Path:
    out = tmp_path / "evil.pt"
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("archive/data.pkl", pkl)
        z.writestr("archive/byteorder", "little")
    return out


def test_reader_refuses_a_foreign_global_and_names_the_file(tmp_path):
    path = _zip_with(tmp_path, pickle.dumps({"w": _Evil()}, protocol=2))
    with pytest.raises(WeightsError, match=r"evil\.pt: .*global (posix|os)\.system.*never loaded"):
        read_state_dict(path)


def test_reader_refuses_non_tensors_and_bad_storages(tmp_path):
    with pytest.raises(WeightsError, match=r"evil\.pt: not a state dict of tensors"):
        read_state_dict(_zip_with(tmp_path, pickle.dumps({"w": [1, 2]}, protocol=2)))
    # a tensor pointing past its storage: take the real file and shrink a storage
    src = zipfile.ZipFile(WEIGHTS_DIR / "s2o_v2.pt")
    bad = tmp_path / "short.pt"
    with zipfile.ZipFile(bad, "w") as z:
        for info in src.infolist():
            data = src.read(info)
            z.writestr(info.filename, data[:4] if info.filename.endswith("/data/0") else data)
    with pytest.raises(WeightsError, match=r"short\.pt: .*storage '0' has 4 bytes"):
        read_state_dict(bad)


def test_reader_refuses_truncated_and_non_zip_files(tmp_path):
    data = (WEIGHTS_DIR / "s2o_v2.pt").read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(WeightsError, match=r"cut\.pt: not a readable weights file"):
        read_state_dict(tmp_path / "cut.pt")
    (tmp_path / "text.pt").write_text("not weights at all\n")
    with pytest.raises(WeightsError, match=r"text\.pt: not a torch weights \(\.pt\) file"):
        read_state_dict(tmp_path / "text.pt")
    with pytest.raises(WeightsError, match=r"gone\.pt: weights file not found"):
        read_state_dict(tmp_path / "gone.pt")


def _torch_read(path):
    from hairsketch.models.config import S2OConfig as Config
    from hairsketch.models.s2onet import S2OGenerator, load_weights

    return load_weights(S2OGenerator(Config.cpu().with_residual()), path)


@pytest.mark.parametrize("read", [read_state_dict, _torch_read], ids=["numpy", "torch"])
def test_readers_refuse_files_and_members_over_the_limits(monkeypatch, read):
    """Both readers, before reading: torch's own loader inflates whatever the zip declares."""
    path = WEIGHTS_DIR / "s2o_v2.pt"
    monkeypatch.setenv("HAIRSKETCH_MAX_FILE_BYTES", "1000")
    with pytest.raises(WeightsError, match=r"s2o_v2\.pt: the file has [\d,]+ bytes, over .*MAX_FILE_BYTES"):
        read(path)
    monkeypatch.delenv("HAIRSKETCH_MAX_FILE_BYTES")
    biggest = max(i.file_size for i in zipfile.ZipFile(path).infolist())
    monkeypatch.setenv("HAIRSKETCH_MAX_ARRAY_BYTES", str(biggest - 1))  # the largest storage: refused
    with pytest.raises(
        WeightsError, match=r"s2o_v2\.pt: member \S+ inflates to [\d,]+ bytes, over .*ARRAY_BYTES"
    ):
        read(path)
    monkeypatch.setenv("HAIRSKETCH_MAX_ARRAY_BYTES", str(biggest))
    assert read(path) is not None


def test_weights_that_do_not_fit_the_config_are_refused(tmp_path):
    state = read_state_dict(WEIGHTS_DIR / "s2o_v2.pt")
    with pytest.raises(WeightsError, match=r"x\.pt: weights do not fit S2OGenerator: down\.0\.weight is"):
        NpS2O(S2OConfig.tiny().with_residual(), state, "x.pt")
    extra = {**state, "head.scale": np.ones(2, np.float32)}
    with pytest.raises(WeightsError, match=r"unexpected keys head\.scale"):
        NpS2O(S2OConfig.cpu().with_residual(), extra, "x.pt")
    del state["head.bias"]
    with pytest.raises(WeightsError, match=r"missing key 'head\.bias'"):
        NpS2O(S2OConfig.cpu().with_residual(), state, "x.pt")


def test_backend_choice():
    assert "torch" in sys.modules  # this test process: auto runs torch
    assert isinstance(load_generator("o2v", backend="auto"), torch.nn.Module)
    assert isinstance(load_generator("v2v", backend="auto"), torch.nn.Module)
    assert load_generator("v2v", backend="numpy").backend == "numpy"
    with using_backend("numpy"):
        assert load_generator("o2v").backend == "numpy"
        assert not inference.is_update(load_generator("o2v"))
    assert isinstance(load_generator("o2v"), torch.nn.Module)  # the default is back
    with pytest.raises(ValueError, match="unknown backend 'onnx'"):
        load_generator("o2v", backend="onnx")


def _run_py(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT), **env},
        timeout=120,
    )


def test_cli_build_never_imports_torch(tmp_path):
    out = tmp_path / "hair.obj"
    code = (
        "import sys\nfrom hairsketch.cli import main\n"
        f"rc = main(['build', {str(SKETCH)!r}, '-o', {str(out)!r}, '--roots', '300'])\n"
        "print('TORCH' if 'torch' in sys.modules else 'NO-TORCH'); sys.exit(rc)\n"
    )
    r = _run_py(code)
    assert r.returncode == 0, r.stderr
    assert "NO-TORCH" in r.stdout and out.stat().st_size > 1000


@pytest.mark.parametrize("choice", ["torch", "numpy"])
def test_cli_build_backend_option(tmp_path, monkeypatch, choice):
    from hairsketch.cli import main

    asked = []
    real = inference._load
    monkeypatch.setattr(inference, "_load", lambda path, mtimes, b: asked.append(b) or real(path, mtimes, b))
    out = tmp_path / "hair.data"
    assert main(["build", str(SKETCH), "-o", str(out), "--roots", "200", "--backend", choice]) == 0
    assert out.is_file() and set(asked) == {choice}
    assert inference.default_backend() == "torch"  # restored after the build


def test_importing_the_pipeline_imports_no_torch():
    r = _run_py("import sys, hairsketch.pipeline, hairsketch.cli; print('torch' in sys.modules)")
    assert r.returncode == 0 and r.stdout.strip() == "False", r.stderr


def test_env_backend_is_checked():
    r = _run_py(
        "from hairsketch.models.inference import load_generator; load_generator('o2v')",
        HAIRSKETCH_BACKEND="fast",
    )
    assert r.returncode != 0 and "HAIRSKETCH_BACKEND='fast' names no backend" in r.stderr


def test_numpy_build_matches_torch_build():
    from scipy.spatial import cKDTree

    from hairsketch.pipeline import build_single_view
    from hairsketch.strands.growth import GrowthConfig

    sketch, growth = Sketch.load(SKETCH), GrowthConfig(n_roots=2000)
    with using_backend("torch"):
        a = build_single_view(sketch, growth=growth).strands
    with using_backend("numpy"):
        b = build_single_view(sketch, growth=growth).strands
    assert len(a) > 1000 and abs(len(a) - len(b)) <= 0.01 * len(a)
    dist = cKDTree(a.points).query(b.points)[0]
    assert dist.mean() < 1e-5 and dist.max() < 1e-4  # metres: the same hair (2e-8 mean when written)


def test_np_forward_output_is_float32():
    net = load_generator("s2o", backend="numpy")
    x = np.zeros((5, 128, 128), np.float32)
    x[2, 40:80, 40:80] = 1
    out = net(x)
    assert out.dtype == np.float32 and out.shape == (2, 128, 128) and not out[:, ~(x[2] > 0)].any()


def test_one_blas_thread_restores_the_count():
    from hairsketch.models.np_forward import _openblas, one_blas_thread

    blas = _openblas()
    if blas is None:
        pytest.skip("numpy's BLAS here is not OpenBLAS")
    before = blas[0]()
    with one_blas_thread():
        assert blas[0]() == 1
    assert blas[0]() == before


@pytest.mark.parametrize("kind", ["v2v", "v2v_plain", "delanoy"])
def test_random_tiny_update_networks_match_torch(tmp_path, kind):
    from hairsketch.models.config import Delanoy2DConfig, V2VConfig
    from hairsketch.models.np_v2v import NpDelanoy2D, NpV2V
    from hairsketch.models.v2vnet import Delanoy2DGenerator, V2VGenerator

    if kind == "delanoy":
        cfg, tnet, nnet = Delanoy2DConfig.tiny(), Delanoy2DGenerator, NpDelanoy2D
    else:
        cfg, tnet, nnet = replace(V2VConfig.tiny(), residual=kind == "v2v"), V2VGenerator, NpV2V
    model = _randomized(tnet(cfg), 5)
    save_weights(model, tmp_path / "w.pt")
    net = nnet(cfg, read_state_dict(tmp_path / "w.pt"))
    rng = np.random.default_rng(6)
    field = rng.uniform(-1, 1, (3, cfg.depth, cfg.volume_size, cfg.volume_size)).astype(np.float32)
    maps = rng.uniform(-1, 1, (3, cfg.image_size, cfg.image_size)).astype(np.float32)
    with torch.inference_mode():
        ref = model(torch.from_numpy(field)[None], torch.from_numpy(maps)[None])[0].numpy()
    out = net(field, maps)
    assert out.shape == field.shape and np.abs(ref).max() > 0.3 and np.abs(ref - out).max() < TOL


def test_shipped_v2vnet_matches_torch_on_a_real_update():
    from hairsketch.core.frame import box_for_grid
    from hairsketch.core.raster import voxelize
    from hairsketch.pipeline import build_single_view, current_maps
    from hairsketch.strands.growth import GrowthConfig

    with using_backend("numpy"):
        hair = build_single_view(Sketch.load(SKETCH), growth=GrowthConfig(n_roots=2000)).strands
    side = Sketch.load(ROOT / "samples" / "sketches" / "side_bob_longer.json")
    t_v2v, n_v2v = load_generator("v2v", backend="torch"), load_generator("v2v", backend="numpy")
    assert inference.is_update(n_v2v) and inference.is_update(t_v2v)
    cfg = t_v2v.config
    rotated = voxelize(hair.rotated(side.view), box_for_grid((cfg.depth, cfg.volume_size, cfg.volume_size)))
    ori, _ = current_maps(rotated, IMAGE_SIZE)
    depth = Bust.default().depth_map(side.view, IMAGE_SIZE, FULL)
    maps = np.concatenate([ori, depth[None]]).astype(np.float32)
    assert np.abs(rotated).max() > 0.5
    a, b = inference.raw_update(t_v2v, rotated, maps), inference.raw_update(n_v2v, rotated, maps)
    assert np.abs(a - b).max() < TOL


def test_reader_gives_only_weights_errors_on_damaged_pickles(tmp_path):
    src = zipfile.ZipFile(WEIGHTS_DIR / "o2v_v2.pt")
    pkl_name = next(n for n in src.namelist() if n.endswith("/data.pkl"))
    pkl = src.read(pkl_name)
    rng = np.random.default_rng(7)
    outcomes = set()
    for trial in range(60):
        bad = bytearray(pkl)
        for i in rng.integers(2, len(bad), 1 + trial % 4):
            bad[i] = int(rng.integers(0, 256))
        path = tmp_path / f"d{trial}.pt"
        with zipfile.ZipFile(path, "w") as z:
            for info in src.infolist():
                z.writestr(info.filename, bytes(bad) if info.filename == pkl_name else src.read(info))
        try:
            read_state_dict(path)
            outcomes.add("read")
        except WeightsError as exc:
            assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc)
            outcomes.add("refused")
    assert "refused" in outcomes


def test_reader_refuses_an_archive_without_a_pickle(tmp_path):
    path = tmp_path / "empty.pt"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("archive/byteorder", "little")
    with pytest.raises(WeightsError, match=r"empty\.pt: not a readable weights file \(no data\.pkl"):
        read_state_dict(path)
