"""Tests of the V2VNet generator, the Delanoy 2D-only baseline and L_ori (tiny preset, CPU)."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from hairsketch.models.blocks import FastConv3d, Residual3d
from hairsketch.models.o2v_losses import o2v_generator_loss, visible_index
from hairsketch.models.o2vnet import O2VConfig, O2VCritic
from hairsketch.models.v2v_losses import invisible_index, ori_loss, v2v_generator_loss
from hairsketch.models.v2vnet import Delanoy2DConfig, Delanoy2DGenerator, V2VConfig, V2VGenerator

torch.set_num_threads(1)

NETS = [(V2VConfig, V2VGenerator), (Delanoy2DConfig, Delanoy2DGenerator)]


def _unit_field(cfg, batch: int = 2, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    v = torch.randn(batch, 3, cfg.depth, cfg.volume_size, cfg.volume_size, generator=g)
    v = v / v.norm(dim=1, keepdim=True)
    return v * (torch.rand(batch, 1, *v.shape[2:], generator=g) > 0.6)


def _maps(cfg, batch: int = 2, seed: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(batch, cfg.map_channels, cfg.image_size, cfg.image_size, generator=g) * 2 - 1


def _n_params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


@pytest.mark.parametrize("residual", [True, False])
def test_tiny_shapes_and_range(residual):
    torch.manual_seed(0)
    cfg = replace(V2VConfig.tiny(), residual=residual)
    y = V2VGenerator(cfg)(_unit_field(cfg), _maps(cfg))
    assert y.shape == (2, 3, 16, 16, 16)
    assert y.abs().max() <= 1.0
    score, feats = O2VCritic(cfg.critic_config())(y, return_features=True)
    assert score.shape == (2,) and len(feats) == 1 + len(cfg.critic_channels)


def test_delanoy_tiny_shapes_and_2d_only():
    torch.manual_seed(0)
    cfg = Delanoy2DConfig.tiny()
    gen = Delanoy2DGenerator(cfg)
    field = _unit_field(cfg)
    y = gen(field, _maps(cfg))
    assert y.shape == (2, 3, 16, 16, 16) and y.abs().max() <= 1.0
    assert not any(isinstance(m, (torch.nn.Conv3d, torch.nn.ConvTranspose3d)) for m in gen.modules())
    assert gen.unet.enc[0][0].body[0].in_channels == 3 * 16 + 3
    other = field.clone()
    other[:, :, -1] = 0.0  # the last depth slice reaches the output through the channels
    assert not torch.allclose(gen(other, _maps(cfg)), y)


def test_paper_presets_build():
    # Built and counted only: no forward pass at 96 x 128 x 128.
    cfg = V2VConfig.paper()
    gen = V2VGenerator(cfg)
    assert [b.body[0].out_channels for b in gen.guide] == [16, 32, 64]
    assert gen.tile_source == (0, 1, 2, 2)
    assert sum(isinstance(m, Residual3d) for m in gen.modules()) == 12  # O2VNet's 3D part has none
    assert [m[0].out_channels for m in gen.unet.up] == [64, 32, 16]
    assert gen.head.out_channels == 4
    assert _n_params(gen) == 2794168
    critic = O2VCritic(cfg.critic_config())
    assert _n_params(critic) == _n_params(O2VCritic(O2VConfig.paper()))
    assert _n_params(Delanoy2DGenerator(Delanoy2DConfig.paper())) == 3520032


def test_cpu_presets_forward():
    torch.manual_seed(0)
    cfg = V2VConfig.cpu()
    gen = V2VGenerator(cfg).eval()
    assert gen.tile_source == (1, 2, 2, 2)
    assert _n_params(gen) == 385264
    assert _n_params(O2VCritic(cfg.critic_config())) == _n_params(O2VCritic(O2VConfig.cpu()))
    field, maps = _unit_field(cfg, batch=1), _maps(cfg, batch=1)
    assert maps.shape == (1, 3, 128, 128)
    with torch.no_grad():
        assert gen(field, maps).shape == (1, 3, 48, 64, 64)
        dcfg = Delanoy2DConfig.cpu()
        assert Delanoy2DGenerator(dcfg).eval()(field, maps).shape == (1, 3, 48, 64, 64)
    assert _n_params(Delanoy2DGenerator(dcfg)) == 418992


@pytest.mark.parametrize(("config_cls", "gen_cls"), NETS)
def test_gradient_reaches_every_parameter(config_cls, gen_cls):
    torch.manual_seed(3)
    cfg = config_cls.tiny()
    gen = gen_cls(cfg)
    y = gen(_unit_field(cfg), _maps(cfg))
    (y * torch.randn_like(y)).sum().backward()
    for name, p in gen.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name


def test_maps_reach_every_depth_through_tiling():
    torch.manual_seed(4)
    cfg = V2VConfig.tiny()
    gen = V2VGenerator(cfg)
    field, maps = _unit_field(cfg), _maps(cfg)
    y = gen(field, maps)
    other = maps.clone()
    other[:, :2] = -other[:, :2]  # a different Lambda*, same D*
    diff = (gen(field, other) - y).abs().amax((0, 1, 3, 4))  # per depth slice
    assert (diff > 1e-4).all()


def test_gate_closed_returns_rotated_input():
    cfg = V2VConfig.tiny()
    gen = V2VGenerator(cfg)
    with torch.no_grad():
        gen.head.bias[3] = -100.0
    field = _unit_field(cfg)
    assert torch.allclose(gen(field, _maps(cfg)), field, atol=1e-6)


def test_fast_conv3d_matches_conv3d():
    torch.manual_seed(5)
    fast = FastConv3d(4, 5, 3, padding=1)
    ref = torch.nn.Conv3d(4, 5, 3, padding=1)
    ref.load_state_dict(fast.state_dict())
    x = torch.randn(1, 4, 6, 7, 8)
    assert torch.allclose(fast(x), ref(x), atol=1e-5)
    fast, ref = fast.double(), ref.double()
    assert torch.allclose(fast(x.double()), ref(x.double()))  # the fallback path


def test_invisible_index_hand_built():
    occ = torch.zeros(1, 4, 2, 3, dtype=torch.bool)  # (B, D, H, W); the camera looks from d = 3
    occ[0, [1, 3], 0, 0] = True  # front d = 3, hidden d = 1
    occ[0, 2, 0, 1] = True  # alone: visible
    occ[0, [0, 1, 2], 1, 0] = True  # front d = 2, hidden d = 0, 1
    occ[0, 0, 1, 2] = True  # alone at the back: visible
    expected = torch.zeros_like(occ)
    expected[0, 1, 0, 0] = expected[0, 0, 1, 0] = expected[0, 1, 1, 0] = True
    assert torch.equal(invisible_index(occ), expected)
    field = torch.zeros(1, 3, 4, 2, 3)
    field[0, 1][occ[0]] = -1.0  # unit -y
    field[0, 0, 3, 1, 0] = 0.6  # |v|^2 = 0.36 < 0.5: not occupied, column (1, 0) keeps front d = 2
    field[0, :, 0, 0, 1] = 0.5  # |v|^2 = 0.75: occupied, behind d = 2 in column (0, 1)
    expected[0, 0, 0, 1] = True
    assert torch.equal(invisible_index(field), expected)


def test_invisible_and_visible_partition_occupied():
    cfg = V2VConfig.tiny()
    field = _unit_field(cfg, seed=6)
    occ = field.square().sum(1) >= 0.5
    inv = invisible_index(field)
    index, valid = visible_index(field)
    vis = torch.zeros_like(occ).flatten(1)
    vis.scatter_(1, index.flatten(1), valid.flatten(1))
    vis = vis.view_as(occ)
    assert torch.equal(inv | vis, occ) and not (inv & vis).any()
    assert inv.sum() > 0


def test_ori_loss_values_and_gradcheck():
    cfg = V2VConfig.tiny()
    rotated = _unit_field(cfg, seed=7)
    inv = invisible_index(rotated)
    assert ori_loss(rotated, rotated, inv) == 0
    moved = rotated + 1.0 * inv.unsqueeze(1)  # off by (1, 1, 1) on Gamma only
    n = inv.sum().item()
    assert torch.isclose(ori_loss(moved, rotated, inv), torch.tensor(3.0 * n / 2))
    assert torch.isclose(ori_loss(moved, rotated, inv, "mean"), torch.tensor(3.0))
    changed = rotated + 1.0 * (~inv).unsqueeze(1)  # changes outside Gamma cost nothing
    assert ori_loss(changed, rotated, inv) == 0
    g = torch.Generator().manual_seed(8)
    r = torch.randn(1, 3, 3, 2, 2, generator=g, dtype=torch.float64)
    idx = invisible_index(r)
    assert idx.any()
    x = torch.randn(1, 3, 3, 2, 2, generator=g, dtype=torch.float64, requires_grad=True)
    for reduction in ("sum", "mean"):
        assert torch.autograd.gradcheck(lambda p, red=reduction: ori_loss(p, r, idx, red), (x,))


@pytest.mark.parametrize("with_projection", [True, False])
def test_generator_loss_combines_and_backpropagates(with_projection):
    torch.manual_seed(9)
    cfg = V2VConfig.tiny()
    gen, critic = V2VGenerator(cfg), O2VCritic(cfg.critic_config())
    real, rotated = _unit_field(cfg, seed=10), _unit_field(cfg, seed=11)
    maps = _maps(cfg)
    orient = maps[:, :2]
    sketch = orient * (torch.rand(2, 1, 32, 32) > 0.8)
    fake = gen(rotated, maps)
    loss = v2v_generator_loss(critic, fake, real, rotated, orient, sketch, with_projection=with_projection)
    base = o2v_generator_loss(critic, fake, real, orient, sketch, with_projection=with_projection)
    ori = ori_loss(fake, rotated, invisible_index(rotated))
    assert ori > 0 and torch.isclose(loss - base, 0.1 * ori, rtol=1e-4)
    loss.backward()
    grads = [p.grad for p in gen.parameters()]
    assert torch.isfinite(loss)
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(g.abs().sum() for g in grads) > 0


def test_bad_inputs_raise():
    cfg = V2VConfig.tiny()
    gen, field, maps = V2VGenerator(cfg), _unit_field(cfg), _maps(cfg)
    with pytest.raises(ValueError, match="V2VGenerator: field"):
        gen(field[:, :, :8], maps)
    with pytest.raises(ValueError, match="V2VGenerator: maps"):
        gen(field, maps[:, :2])
    with pytest.raises(ValueError, match="V2VGenerator: maps"):
        gen(field, maps[:1])
    with pytest.raises(ValueError, match="Delanoy2DGenerator: maps"):
        Delanoy2DGenerator(Delanoy2DConfig.tiny())(field, maps[..., :16, :16])
    with pytest.raises(ValueError, match="unet_blocks"):
        V2VConfig(unet_blocks=(1, 2))
    with pytest.raises(ValueError, match="guide_channels"):
        V2VConfig(guide_channels=(8, 16))
    with pytest.raises(ValueError, match="multiple"):
        V2VConfig(volume_size=72)
    with pytest.raises(ValueError, match="positive"):
        Delanoy2DConfig(unet_blocks=(0, 1, 1, 1))
    with pytest.raises(ValueError, match="invisible_index"):
        invisible_index(torch.rand(1, 4, 4, 4))
    inv = invisible_index(field)
    with pytest.raises(ValueError, match="ori_loss: index"):
        ori_loss(field, field, inv.float())
    with pytest.raises(ValueError, match="ori_loss: pred"):
        ori_loss(field, field[:1], inv)
    with pytest.raises(ValueError, match="unknown reduction"):
        ori_loss(field, field, inv, "max")
    critic = O2VCritic(cfg.critic_config())
    with pytest.raises(ValueError, match="orientation and sketch"):
        v2v_generator_loss(critic, field, field, field)
    with pytest.raises(ValueError, match="v2v_generator_loss: rotated"):
        v2v_generator_loss(critic, field, field, field[:1], with_projection=False)
