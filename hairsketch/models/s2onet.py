"""S2ONet: sketch + mask -> dense 2D orientation map (paper section 3.1).

Conventions
-----------
* Generator input ``(B, 3, H, W)`` float: channels ``(sx, sy, mask)``, the
  oriented sketch map in [-1, 1] (x right, y as stored in the sketch image)
  and the binary hair mask in {0, 1} at index ``config.mask_channel`` (2).
* Generator output ``(B, 2, H, W)`` float in [-1, 1]: the 2D orientation
  ``(x, y)``, ``tanh`` then multiplied by the mask, so it is exactly zero
  outside the hair.
* Residual variant (``config.residual``, our addition; the paper's S2ONet has
  neither part): the input has two more channels, ``(dx, dy)`` at indices 3, 4,
  the Laplacian diffusion of the strokes over the mask
  (:func:`hairsketch.models.laplace.diffuse_strokes`). The network predicts a
  correction to that diffusion, from a head initialized to zero, so an
  untrained network *is* the diffusion. A full-resolution path (two 3 x 3
  convs on the input, never downsampled) joins the decoder before the head,
  and at stroke pixels the output is the stroke itself.
* Critic input ``(B, 5, H, W)`` = ``cat([orientation (2), condition (3)], 1)``
  (see :func:`critic_input`); output ``(B,)`` scores, high = real (WGAN).
* Critic features: ``features[0]`` is the critic input itself, and
  ``features[k]`` (k >= 1) is the output of conv layer k after its
  LeakyReLU. With 4 conv layers the layers 0..4 are those named by the
  paper's style loss (n = {0, 1, 2, 3, 4}).

Topology choices (the paper's figure gives only channel counts): the three
downsampling modules are all ``Conv2d(k=4, s=2, p=1) + InstanceNorm + ReLU``
(128 -> 16 px at the bottleneck), the three upsampling modules are
``ConvTranspose2d(k=4, s=2, p=1) + InstanceNorm + ReLU`` (16 -> 128 px), the
residual blocks are ``conv3-IN-ReLU-conv3-IN + skip`` at the bottleneck
width, and a final ``Conv2d(k=3)`` maps to 2 channels. The critic uses 4
conv layers (the figure caption; the text says five) ``Conv2d(k=4, s=2,
p=1) + LeakyReLU(0.2)``, no normalization (WGAN-GP), no dropout, then one
linear layer to a scalar.
"""

from __future__ import annotations

import os

import torch
from torch import nn

from hairsketch.models.blocks import Residual2d
from hairsketch.models.config import S2OConfig, WeightsError

__all__ = [
    "S2OConfig",
    "S2OGenerator",
    "S2OCritic",
    "WeightsError",
    "critic_input",
    "load_weights",
    "save_weights",
]


class S2OGenerator(nn.Module):
    """Encoder - residual blocks - decoder generator of S2ONet.

    Shape: input ``(B, in_channels, H, W)`` with H, W multiples of
    ``2 ** len(down_channels)``; output ``(B, out_channels, H, W)`` in
    [-1, 1], zero wherever the mask channel is zero.
    """

    def __init__(self, config: S2OConfig | None = None) -> None:
        super().__init__()
        self.config = config = config or S2OConfig()
        down: list[nn.Module] = []
        c = config.in_channels
        for out in config.down_channels:
            down += [
                nn.Conv2d(c, out, 4, stride=2, padding=1),
                nn.InstanceNorm2d(out, affine=True),
                nn.ReLU(inplace=True),
            ]
            c = out
        self.down = nn.Sequential(*down)
        self.residual = nn.Sequential(*(Residual2d(c) for _ in range(config.n_residual)))
        up: list[nn.Module] = []
        for out in config.up_channels:
            up += [
                nn.ConvTranspose2d(c, out, 4, stride=2, padding=1),
                nn.InstanceNorm2d(out, affine=True),
                nn.ReLU(inplace=True),
            ]
            c = out
        self.up = nn.Sequential(*up)
        self.fine: nn.Module | None = None
        if config.residual:
            f = config.full_res_channels
            self.fine = nn.Sequential(
                nn.Conv2d(config.in_channels, f, 3, padding=1),
                nn.ReLU(inplace=True),
                nn.Conv2d(f, f, 3, padding=1),
                nn.ReLU(inplace=True),
            )
            c += f
        self.head = nn.Conv2d(c, config.out_channels, 3, padding=1)
        if config.residual:  # an untrained residual network is the diffusion itself
            nn.init.zeros_(self.head.weight)
            nn.init.zeros_(self.head.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        factor = 2 ** len(cfg.down_channels)
        if x.ndim != 4 or x.shape[1] != cfg.in_channels:
            raise ValueError(f"S2OGenerator: expected (B, {cfg.in_channels}, H, W), got {tuple(x.shape)}")
        if x.shape[2] % factor or x.shape[3] % factor:
            raise ValueError(f"S2OGenerator: H, W must be multiples of {factor}, got {tuple(x.shape[2:])}")
        mask = x[:, cfg.mask_channel : cfg.mask_channel + 1]
        y = self.up(self.residual(self.down(x)))
        if self.fine is None:
            return torch.tanh(self.head(y)) * mask
        stroke = x[:, :2]
        out = x[:, 3:5] + self.head(torch.cat([y, self.fine(x)], 1))
        on_stroke = stroke.abs().sum(1, keepdim=True) > 0
        return torch.where(on_stroke, stroke, out) * mask


class S2OCritic(nn.Module):
    """Conditional WGAN-GP critic of S2ONet (no normalization, no dropout).

    Shape: input ``(B, out_channels + in_channels, S, S)`` with S =
    ``config.image_size``; output ``(B,)``.
    """

    def __init__(self, config: S2OConfig | None = None) -> None:
        super().__init__()
        self.config = config = config or S2OConfig()
        c = config.out_channels + config.in_channels
        layers: list[nn.Module] = []
        for out in config.critic_channels:
            layers.append(
                nn.Sequential(
                    nn.Conv2d(c, out, 4, stride=2, padding=1),
                    nn.LeakyReLU(config.critic_slope),
                )
            )
            c = out
        self.convs = nn.ModuleList(layers)
        side = config.image_size // 2 ** len(config.critic_channels)
        self.linear = nn.Linear(c * side * side, 1)

    def forward(
        self, x: torch.Tensor, return_features: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, list[torch.Tensor]]:
        """Score ``(B,)``; with ``return_features`` also the list of
        ``1 + len(critic_channels)`` feature maps (index 0 = ``x``)."""
        cfg = self.config
        c = cfg.out_channels + cfg.in_channels
        s = cfg.image_size
        if x.ndim != 4 or tuple(x.shape[1:]) != (c, s, s):
            raise ValueError(f"S2OCritic: expected (B, {c}, {s}, {s}), got {tuple(x.shape)}")
        feats = [x]
        for conv in self.convs:
            feats.append(conv(feats[-1]))
        score = self.linear(feats[-1].flatten(1)).squeeze(1)
        return (score, feats) if return_features else score


def critic_input(result: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
    """Concatenate an orientation map ``(B, 2, H, W)`` with its condition
    ``(B, 3, H, W)`` into the critic input ``(B, 5, H, W)``."""
    return torch.cat([result, cond], dim=1)


def save_weights(model: nn.Module, path: str | os.PathLike) -> None:
    """Write ``model.state_dict()`` (tensors only) with ``torch.save``."""
    torch.save(model.state_dict(), os.fspath(path))


def load_weights(model: nn.Module, path: str | os.PathLike) -> nn.Module:
    """Load a state dict saved by :func:`save_weights` into ``model``, strictly.

    Uses ``weights_only=True`` (no pickled objects). Raises
    :class:`WeightsError` naming the file if it is missing, unreadable, not
    a state dict, or its keys / shapes do not match the model, and before reading it when it
    is over the size limits (:func:`~hairsketch.models.np_weights.check_sizes`).
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise WeightsError(f"{path}: weights file not found")
    from hairsketch.limits import not_a
    from hairsketch.models.np_weights import check_sizes

    check_sizes(path)

    with open(path, "rb") as f:
        head = f.read(8)
    if not head.startswith(b"PK\x03\x04"):  # torch's zip format; never pass on torch's unsafe advice
        raise WeightsError(f"{path}: {not_a('torch weights (.pt)', head, b'PK')}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unpickling / zip errors vary by torch version
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "weights_only" in str(exc):
            first = "it holds objects other than tensors, which are never loaded"
        raise WeightsError(f"{path}: not a readable weights file ({first})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise WeightsError(f"{path}: not a state dict of tensors")
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise WeightsError(f"{path}: weights do not fit {type(model).__name__}: {exc}") from exc
    return model
