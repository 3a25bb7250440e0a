"""Tests of the O2VNet generator, critic and losses (tiny preset, CPU)."""

from __future__ import annotations

import pytest
import torch

from hairsketch.models.o2v_losses import (
    laplacian,
    laplacian_loss,
    o2v_critic_loss,
    o2v_generator_loss,
    proj_loss,
    projection,
    visible_index,
)
from hairsketch.models.o2vnet import O2VConfig, O2VCritic, O2VGenerator

torch.set_num_threads(1)


def _unit_field(cfg: O2VConfig, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    v = torch.randn(2, 3, cfg.depth, cfg.volume_size, cfg.volume_size, generator=g)
    v = v / v.norm(dim=1, keepdim=True)
    occ = torch.rand(2, 1, *v.shape[2:], generator=g) > 0.6
    return v * occ


def test_tiny_shapes():
    torch.manual_seed(0)
    cfg = O2VConfig.tiny()
    gen, critic = O2VGenerator(cfg), O2VCritic(cfg)
    y = gen(torch.rand(2, 3, 32, 32))
    assert y.shape == (2, 3, 16, 16, 16)
    assert y.abs().max() <= 1.0
    score, feats = critic(y, return_features=True)
    assert score.shape == (2,)
    assert feats[0] is y and len(feats) == 1 + len(cfg.critic_channels)


def test_bad_inputs_raise():
    cfg = O2VConfig.tiny()
    with pytest.raises(ValueError, match="O2VGenerator"):
        O2VGenerator(cfg)(torch.rand(1, 2, 32, 32))
    with pytest.raises(ValueError, match="O2VCritic"):
        O2VCritic(cfg)(torch.rand(1, 3, 8, 16, 16))
    with pytest.raises(ValueError, match="volume_size"):
        O2VConfig(volume_size=96)
    with pytest.raises(ValueError, match="visible_index"):
        visible_index(torch.rand(1, 4, 4, 4))


def test_paper_preset_channels():
    # Built and inspected only: a forward of the 96 x 128 x 128 model takes
    # about 1.5 s on 2 threads (more on 1), so it is skipped here.
    cfg = O2VConfig.paper()
    gen = O2VGenerator(cfg)
    assert [b.body[0].out_channels for b in gen.encoder] == [16, 32, 64]
    assert len(gen.decoders) == 3
    for dec in gen.decoders:
        deconvs = [m for m in dec if isinstance(m, torch.nn.ConvTranspose2d)]
        assert [m.out_channels for m in deconvs] == [128, 128, 128]
        assert dec[-1].out_channels == 96
    assert [m[0].out_channels for m in gen.down] == [32, 64]
    assert [m[0].out_channels for m in gen.up] == [32, 16]
    assert all(isinstance(t, torch.nn.Identity) for t in gen.tile)  # channels match exactly
    assert gen.head.out_channels == 3


def test_cpu_preset_shape_and_size():
    torch.manual_seed(0)
    gen = O2VGenerator(O2VConfig.cpu()).eval()
    with torch.no_grad():
        y = gen(torch.rand(1, 3, 128, 128))
    assert y.shape == (1, 3, 48, 64, 64)
    assert sum(p.numel() for p in gen.parameters()) == 292670


@pytest.mark.parametrize("with_projection", [True, False])
def test_generator_loss_gradients(with_projection):
    torch.manual_seed(1)
    cfg = O2VConfig.tiny()
    gen, critic = O2VGenerator(cfg), O2VCritic(cfg)
    real = _unit_field(cfg)
    inp = torch.rand(2, 3, 32, 32)
    orient = torch.rand(2, 2, 32, 32) * 2 - 1
    sketch = orient * (torch.rand(2, 1, 32, 32) > 0.8)
    loss = o2v_generator_loss(critic, gen(inp), real, orient, sketch, with_projection=with_projection)
    loss.backward()
    grads = [p.grad for p in gen.parameters()]
    assert torch.isfinite(loss)
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(g.abs().sum() for g in grads) > 0
    critic.zero_grad()
    d_loss = o2v_critic_loss(critic, real, gen(inp))
    d_loss.backward()
    assert all(torch.isfinite(p.grad).all() for p in critic.parameters())


def test_projection_terms_change_loss():
    torch.manual_seed(2)
    cfg = O2VConfig.tiny()
    critic = O2VCritic(cfg)
    real = _unit_field(cfg)
    fake = torch.rand_like(real) * 2 - 1
    orient = torch.rand(2, 2, 32, 32)
    a = o2v_generator_loss(critic, fake, real, orient, orient, with_projection=True)
    b = o2v_generator_loss(critic, fake, real, with_projection=False)
    assert a > b
    with pytest.raises(ValueError, match="orientation and sketch"):
        o2v_generator_loss(critic, fake, real)


def test_visible_index_front_most():
    occ = torch.zeros(1, 4, 2, 3, dtype=torch.bool)
    occ[0, 1, 0, 0] = occ[0, 3, 0, 0] = True  # front-most d = 3
    occ[0, 0, 1, 2] = True  # only d = 0
    occ[0, 2, 0, 1] = True
    index, valid = visible_index(occ)
    expected_valid = torch.tensor([[[True, True, False], [False, False, True]]])
    assert torch.equal(valid, expected_valid)
    hw = 6
    assert index[0, 0, 0] == 3 * hw + 0
    assert index[0, 0, 1] == 2 * hw + 1
    assert index[0, 1, 2] == 0 * hw + 5
    field = torch.zeros(1, 3, 4, 2, 3)
    field[0, 2][occ[0]] = 1.0  # unit z
    field[0, 0, 3, 1, 0] = 0.5  # |v|^2 = 0.25 < 0.5: not occupied, column stays empty
    i2, v2 = visible_index(field)
    assert torch.equal(i2, index) and torch.equal(v2, valid)


def test_projection_of_truth_is_zero_loss():
    cfg = O2VConfig.tiny()
    real = _unit_field(cfg, seed=3)
    index, valid = visible_index(real)
    proj = projection(real, index, valid)
    d = index // (16 * 16)
    ref = real[:, :2].gather(2, d[:, None, None].expand(2, 2, 1, 16, 16)).squeeze(2) * valid[:, None]
    assert torch.equal(proj, ref)
    region = torch.ones(2, 16, 16, dtype=torch.bool)
    assert proj_loss(real, index, valid, proj, region) == 0
    assert proj_loss(real, index, valid, proj + 0.5, region) > 0
    # half resolution: 2 x 2 repetition onto a 32 px target
    big = proj.repeat_interleave(2, -2).repeat_interleave(2, -1)
    assert proj_loss(real, index, valid, big, torch.ones(2, 32, 32, dtype=torch.bool)) == 0
    assert proj_loss(real, index, valid, big + 1, torch.ones(2, 32, 32, dtype=torch.bool), "sum") > 0


def test_laplacian_loss():
    cfg = O2VConfig.tiny()
    real = _unit_field(cfg, seed=4)
    assert laplacian_loss(real, real) == 0
    assert laplacian_loss(real + 0.1 * torch.randn_like(real), real) > 0
    const = torch.full((1, 3, 4, 5, 6), 0.7)
    assert torch.allclose(laplacian(const), torch.zeros_like(const), atol=1e-6)
    lin = torch.arange(6.0).expand(1, 1, 4, 5, 6)  # linear in w: zero inside, not at the faces
    lap = laplacian(lin)
    assert torch.allclose(lap[..., 1:-1], torch.zeros_like(lap[..., 1:-1]), atol=1e-6)
    assert torch.isclose(lap[0, 0, 1, 1, 0], torch.tensor(1.0 / 5.0))


def test_gradcheck_projection_and_laplacian():
    g = torch.Generator().manual_seed(5)
    real = torch.randn(1, 3, 3, 2, 2, generator=g, dtype=torch.float64)
    index, valid = visible_index(real)
    target = torch.randn(1, 2, 4, 4, generator=g, dtype=torch.float64)
    region = torch.ones(1, 4, 4, dtype=torch.bool)
    x = torch.randn(1, 3, 3, 2, 2, generator=g, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda p: projection(p, index, valid), (x,))
    assert torch.autograd.gradcheck(lambda p: proj_loss(p, index, valid, target, region), (x,))
    assert torch.autograd.gradcheck(laplacian, (x,))
    assert torch.autograd.gradcheck(lambda p: laplacian_loss(p, real), (x,))


def test_normalized_projection_compares_directions_only():
    from hairsketch.models.o2v_losses import proj_loss, visible_index

    field = torch.zeros(1, 3, 4, 2, 2)
    field[0, :, 2] = torch.tensor([0.6, 0.0, 0.8]).view(3, 1, 1)  # a tangent tilted toward the camera
    index, valid = visible_index(field)
    target = torch.zeros(1, 2, 2, 2)
    target[0, 0] = 1.0  # the map's unit 2D direction: +x
    region = torch.ones(1, 2, 2, dtype=torch.bool)
    assert proj_loss(field, index, valid, target, region) == pytest.approx(0.16, abs=1e-6)  # (0.6 - 1)^2
    assert proj_loss(field, index, valid, target, region, normalized=True) < 1e-5
    field.requires_grad_(True)
    proj_loss(field, index, valid, target * -1, region, normalized=True).backward()
    assert torch.isfinite(field.grad).all() and field.grad.abs().sum() > 0
