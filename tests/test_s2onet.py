"""S2ONet generator, critic, losses and weight loading (tiny preset, CPU)."""

import dataclasses
import time

import pytest
import torch
from torch import nn

from hairsketch.models.losses import (
    content_loss,
    critic_loss,
    gradient_penalty,
    gram,
    s2o_generator_loss,
    style_loss,
)
from hairsketch.models.s2onet import (
    S2OConfig,
    S2OCritic,
    S2OGenerator,
    WeightsError,
    critic_input,
    load_weights,
    save_weights,
)

torch.set_num_threads(1)
TINY = S2OConfig.tiny()


def _batch(b=2, s=TINY.image_size, seed=0):
    g = torch.Generator().manual_seed(seed)
    sketch = torch.rand(b, 2, s, s, generator=g) * 2 - 1
    mask = torch.zeros(b, 1, s, s)
    mask[:, :, s // 4 : 3 * s // 4, s // 8 : 7 * s // 8] = 1
    cond = torch.cat([sketch * mask, mask], 1)
    real = (torch.rand(b, 2, s, s, generator=g) * 2 - 1) * mask
    return cond, real


def _nets(cfg=TINY):
    torch.manual_seed(0)
    return S2OGenerator(cfg), S2OCritic(cfg)


def test_shapes_and_mask():
    gen, critic = _nets()
    cond, _ = _batch()
    out = gen(cond)
    assert out.shape == (2, 2, 32, 32)
    outside = cond[:, 2:3].expand_as(out) == 0
    assert torch.all(out[outside] == 0)
    assert out.abs().max() <= 1
    assert out[~outside].abs().sum() > 0
    score, feats = critic(critic_input(out, cond), return_features=True)
    assert score.shape == (2,)
    assert len(feats) == 5
    assert [f.shape[1] for f in feats] == [5, 4, 8, 8, 8]
    assert [f.shape[-1] for f in feats] == [32, 16, 8, 4, 2]
    assert torch.equal(feats[0], critic_input(out, cond))
    assert torch.equal(critic(critic_input(out, cond)), score)


def test_bad_inputs():
    gen, critic = _nets()
    with pytest.raises(ValueError):
        gen(torch.zeros(1, 2, 32, 32))
    with pytest.raises(ValueError):
        gen(torch.zeros(1, 3, 36, 36))
    with pytest.raises(ValueError):
        critic(torch.zeros(1, 5, 64, 64))
    with pytest.raises(ValueError):
        S2OConfig(image_size=100)
    with pytest.raises(ValueError):
        S2OConfig(up_channels=(8, 8))


def _out_channels(module, kind):
    return [m.out_channels for m in module.modules() if type(m) is kind]


def test_paper_preset_sizes():
    cfg = S2OConfig.paper()
    gen, critic = S2OGenerator(cfg), S2OCritic(cfg)
    assert _out_channels(gen.down, nn.Conv2d) == [32, 64, 128]
    assert _out_channels(gen.up, nn.ConvTranspose2d) == [64, 32, 16]
    assert len(gen.residual) == 8
    assert gen.head.out_channels == 2
    assert _out_channels(critic, nn.Conv2d) == [64, 128, 256, 512]
    assert critic.convs[0][0].in_channels == 5
    assert critic.linear.in_features == 512 * 8 * 8
    assert not any(isinstance(m, (nn.BatchNorm2d, nn.Dropout)) for m in critic.modules())
    cond, _ = _batch(1, 128)
    with torch.no_grad():
        t = time.perf_counter()
        out = gen(cond)
        assert time.perf_counter() - t < 2.0
        assert critic(critic_input(out, cond)).shape == (1,)
    assert out.shape == (1, 2, 128, 128)


def test_cpu_preset_topology():
    cfg = S2OConfig.cpu()
    gen = S2OGenerator(cfg)
    assert _out_channels(gen.down, nn.Conv2d) == [16, 32, 64]
    assert cfg.image_size == 128 and 4 <= cfg.n_residual <= 8


def test_generator_loss_grads():
    gen, critic = _nets()
    cond, real = _batch()
    loss = s2o_generator_loss(critic, gen(cond), real, cond)
    assert loss.ndim == 0 and torch.isfinite(loss)
    loss.backward()
    grads = [p.grad for p in gen.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(g.abs().sum() for g in grads) > 0


def test_critic_loss_grads():
    gen, critic = _nets()
    cond, real = _batch()
    loss = critic_loss(critic, real, gen(cond), cond)
    loss.backward()
    grads = [p.grad for p in critic.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(g.abs().sum() for g in grads) > 0
    assert all(p.grad is None for p in gen.parameters())


class _Linear(nn.Module):
    def __init__(self, w):
        super().__init__()
        self.w = nn.Parameter(w)

    def forward(self, x):
        return (x * self.w).sum((1, 2, 3))


def test_gradient_penalty_linear_critic():
    torch.manual_seed(1)
    w = torch.randn(5, 4, 4, dtype=torch.float64) * 0.3
    critic = _Linear(w)
    cond, real = (t.double() for t in _batch(3, 4))
    fake = torch.randn_like(real)
    norm = w[:2].norm()  # d score / d map = w over the 2 map channels
    expected = 10.0 * (norm - 1) ** 2
    gp = gradient_penalty(critic, real, fake, cond)
    assert torch.allclose(gp, expected)
    assert torch.allclose(gradient_penalty(critic, real, fake, cond, 2.0), expected / 5)
    gp.backward()  # create_graph: the penalty reaches the critic's weights
    assert critic.w.grad[:2].abs().sum() > 0


def test_critic_loss_linear_value():
    w = torch.zeros(5, 4, 4, dtype=torch.float64)
    w[0] = 0.25  # ||w[:2]|| = 1 -> no penalty
    critic = _Linear(w)
    cond, real = (t.double() for t in _batch(2, 4))
    fake = real + 1.0
    loss = critic_loss(critic, real, fake, cond)
    assert torch.allclose(loss, torch.tensor(16 * 0.25, dtype=torch.float64))


def test_gram_known():
    f = torch.tensor([[[[1.0, 2.0]], [[3.0, 4.0]]]])  # (1, N=2, 1, M=2)
    a = torch.tensor([[5.0, 11.0], [11.0, 25.0]])
    assert torch.allclose(gram(f)[0], a / (2 * 2 * 2))
    with pytest.raises(ValueError):
        gram(torch.zeros(2, 3))


def test_style_matches_paper_formula():
    torch.manual_seed(2)
    a, b = torch.randn(2, 3, 4, 5, dtype=torch.float64).unbind(0)
    a, b = a[None], b[None]
    raw = lambda f: f.flatten(2) @ f.flatten(2).transpose(1, 2)  # noqa: E731
    expected = (raw(a) - raw(b)).square().sum() / (4 * 3**2 * 20**2)
    assert torch.allclose(style_loss([a], [b], layers=(0,)), expected)
    assert style_loss([a], [a], layers=(0,)) == 0
    with pytest.raises(ValueError):
        style_loss([a], [b], layers=(1,))


def test_content_zero_is_pixel_mse():
    cond, real = _batch()
    fake = torch.rand_like(real)
    f_fake = [critic_input(fake, cond)]
    f_real = [critic_input(real, cond)]
    got = content_loss(f_fake, f_real, layers=(0,))
    assert torch.allclose(got, nn.functional.mse_loss(fake, real))


def test_gradcheck_gram_style():
    torch.manual_seed(3)
    a = torch.randn(2, 3, 2, 2, dtype=torch.float64, requires_grad=True)
    b = torch.randn(2, 3, 2, 2, dtype=torch.float64)
    assert torch.autograd.gradcheck(gram, (a,))
    assert torch.autograd.gradcheck(lambda x: style_loss([x], [b], (0,)), (a,))
    assert torch.autograd.gradcheck(lambda x: content_loss([x], [b], (0,)), (a,))


def test_weights_round_trip(tmp_path):
    gen, _ = _nets()
    path = tmp_path / "gen.pt"
    save_weights(gen, path)
    torch.manual_seed(5)
    other = S2OGenerator(TINY)
    cond, _ = _batch()
    assert not torch.equal(other(cond), gen(cond))
    load_weights(other, path)
    assert torch.equal(other(cond), gen(cond))


def test_weights_errors(tmp_path):
    gen, critic = _nets()
    with pytest.raises(WeightsError, match="missing.pt"):
        load_weights(gen, tmp_path / "missing.pt")
    bad = tmp_path / "garbage.pt"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(WeightsError, match="garbage.pt"):
        load_weights(gen, bad)
    wrong = tmp_path / "critic.pt"
    save_weights(critic, wrong)
    with pytest.raises(WeightsError, match="critic.pt"):
        load_weights(gen, wrong)
    other = tmp_path / "wide.pt"
    wide = dataclasses.replace(TINY, down_channels=(4, 8, 16))  # same keys
    save_weights(S2OGenerator(wide), other)
    with pytest.raises(WeightsError, match="wide.pt"):
        load_weights(gen, other)
