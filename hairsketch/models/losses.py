"""S2ONet losses (paper section 3.1, Eqs. L_Gs, L_content, L_style, L_Ds).

Sign convention: the critic scores *real* maps high (the usual WGAN-GP
form). The paper writes ``L_D = D(real) - D(fake) + lambda * L_gp``, which
is the same objective with the critic's sign flipped.

Definitions (``F_l`` = critic feature ``(B, N_l, H_l, W_l)``, ``M_l =
H_l * W_l``, feature 0 = the critic input ``cat([map, cond])``):

* ``content(l) = 1/2 * mean_{b, k} sum_i (F_fake - F_real)[b, i, k]^2``:
  the paper's ``1/2 sum_{i,j}``, divided by the number of positions ``M_l``
  and averaged over the batch. For l = 0 the condition channels cancel,
  so with a 2-channel map ``content(0) == mean((fake - real) ** 2)``, the
  per-pixel MSE.
* ``gram(F) = F F^T / (2 N M)`` per sample, so that
  ``style(l) = mean_b sum_{i,j} (gram_fake - gram_real)^2
  = mean_b 1 / (4 N^2 M^2) sum_{i,j} (A_fake - A_real)^2`` exactly as in
  the paper, with ``A = F F^T`` the raw Gram matrix.
* ``gradient_penalty = weight * mean_b (||dD/dx_hat||_2 - 1)^2``, the
  gradient taken w.r.t. the interpolated orientation map only (the
  condition is fixed), the norm over all its (C, H, W) entries, ``x_hat =
  eps * real + (1 - eps) * fake`` with one ``eps ~ U[0, 1]`` per sample.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

from hairsketch.models.s2onet import critic_input

__all__ = [
    "content_loss",
    "critic_loss",
    "gradient_penalty",
    "gram",
    "s2o_generator_loss",
    "style_loss",
]

Critic = Callable[..., torch.Tensor]

CONTENT_LAYERS = (0, 2)
STYLE_LAYERS = (0, 1, 2, 3, 4)


def gram(f: torch.Tensor) -> torch.Tensor:
    """Normalized Gram matrices ``F F^T / (2 N M)``.

    f : (B, N, H, W) -> (B, N, N), with M = H * W.
    """
    if f.ndim != 4:
        raise ValueError(f"gram: expected (B, N, H, W), got {tuple(f.shape)}")
    b, n, h, w = f.shape
    v = f.reshape(b, n, h * w)
    return v @ v.transpose(1, 2) / (2.0 * n * h * w)


def _check(feats_fake: Sequence, feats_real: Sequence, layers: Sequence[int]) -> None:
    if len(feats_fake) != len(feats_real):
        raise ValueError("feature lists of fake and real differ in length")
    for layer in layers:
        if not 0 <= layer < len(feats_fake):
            raise ValueError(f"layer {layer} not in the {len(feats_fake)} critic feature layers")


def content_loss(
    feats_fake: Sequence[torch.Tensor],
    feats_real: Sequence[torch.Tensor],
    layers: Sequence[int] = CONTENT_LAYERS,
) -> torch.Tensor:
    """Sum over ``layers`` of ``content(l)`` (see module docstring); scalar."""
    _check(feats_fake, feats_real, layers)
    total = feats_fake[0].new_zeros(())
    for layer in layers:
        d = feats_fake[layer] - feats_real[layer]
        total = total + 0.5 * d.square().sum(1).mean()
    return total


def style_loss(
    feats_fake: Sequence[torch.Tensor],
    feats_real: Sequence[torch.Tensor],
    layers: Sequence[int] = STYLE_LAYERS,
) -> torch.Tensor:
    """Sum over ``layers`` of ``style(l)`` (see module docstring); scalar."""
    _check(feats_fake, feats_real, layers)
    total = feats_fake[0].new_zeros(())
    for layer in layers:
        d = gram(feats_fake[layer]) - gram(feats_real[layer])
        total = total + d.square().sum((1, 2)).mean()
    return total


def _scored(critic: Critic, x: torch.Tensor, cond: torch.Tensor | None) -> torch.Tensor:
    return critic(x if cond is None else critic_input(x, cond))


def gradient_penalty(
    critic: Critic,
    real: torch.Tensor,
    fake: torch.Tensor,
    cond: torch.Tensor | None = None,
    weight: float = 10.0,
) -> torch.Tensor:
    """WGAN-GP penalty (lambda = ``weight``); scalar with a graph to the
    critic's parameters (``create_graph=True``).

    real, fake : (B, ...) the critic's subject (S2ONet: (B, 2, H, W) maps;
    O2VNet: (B, 3, D, H, W) fields), one eps per sample. cond : (B, 3, H, W)
    concatenated to the subject (``critic_input``), or None for an
    unconditional critic. The gradient is taken w.r.t. the subject only.
    """
    eps = torch.rand(real.shape[0], *([1] * (real.ndim - 1)), dtype=real.dtype, device=real.device)
    x_hat = (eps * real.detach() + (1 - eps) * fake.detach()).requires_grad_(True)
    score = _scored(critic, x_hat, None if cond is None else cond.detach())
    (grad,) = torch.autograd.grad(score.sum(), x_hat, create_graph=True)
    norm = grad.flatten(1).norm(dim=1)
    return weight * (norm - 1).square().mean()


def critic_loss(
    critic: Critic,
    real: torch.Tensor,
    fake: torch.Tensor,
    cond: torch.Tensor | None = None,
    gp_weight: float = 10.0,
) -> torch.Tensor:
    """``mean D(fake) - mean D(real) + gradient_penalty``; scalar.

    ``fake`` is detached, so no gradient reaches the generator.
    """
    fake = fake.detach()
    d_fake = _scored(critic, fake, cond).mean()
    d_real = _scored(critic, real, cond).mean()
    return d_fake - d_real + gradient_penalty(critic, real, fake, cond, gp_weight)


def s2o_generator_loss(
    critic: Critic,
    fake: torch.Tensor,
    real: torch.Tensor,
    cond: torch.Tensor,
    alpha: float = 0.01,
    beta: float = 5.0,
    content_layers: Sequence[int] = CONTENT_LAYERS,
    style_layers: Sequence[int] = STYLE_LAYERS,
) -> torch.Tensor:
    """``-mean D(fake) + alpha * content + beta * style``; scalar.

    ``critic(x, return_features=True)`` must return ``(score, features)``.
    The real features are computed without a graph. Only the generator
    should be stepped on this loss (the critic's grads it leaves are
    meaningless; zero them before the critic step).
    """
    score, f_fake = critic(critic_input(fake, cond), return_features=True)
    with torch.no_grad():
        _, f_real = critic(critic_input(real, cond), return_features=True)
    return (
        -score.mean()
        + alpha * content_loss(f_fake, f_real, content_layers)
        + beta * style_loss(f_fake, f_real, style_layers)
    )
