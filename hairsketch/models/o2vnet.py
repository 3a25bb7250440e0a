"""O2VNet: 2D orientation map + bust depth -> 3D orientation field (paper section 3.2).

Conventions
-----------
* Generator input ``(B, 3, S, S)`` float, S = ``config.image_size``:
  channels ``(ox, oy, depth)``: the dense 2D orientation map in world
  ``(x, y)`` axes (y up, components in [-1, 1], zero outside the hair) and
  the normalized bust depth map in [0, 1] (0 = no hit).
* Generator output ``(B, 3, D, H, W)`` float in [-1, 1] (``tanh``): the
  field components ``(x, y, z)`` world, laid out as in
  :mod:`hairsketch.core.frame` (``d`` toward the camera, ``h`` down, ``w``
  along x). Targets are unit vectors in occupied cells and zero elsewhere;
  a cell counts as occupied when ``|v|^2 >= 0.5``.
* Depth from channels: each of the three axis decoders (X, Y, Z) ends in a
  ``Conv2d(k=1)`` with D output channels; decoder ``a``'s channel ``k`` at
  pixel ``(h, w)`` is component ``a`` of the cell ``(d = k, h, w)``. The
  three ``(B, D, H, W)`` maps are stacked along dim 1 into ``(B, 3, D, H, W)``.
* Critic input ``(B, 3, D, H, W)``: the field alone (unconditional, as the
  Hair-GAN discriminator); output ``(B,)``, high = real. ``features[0]`` is
  the input, ``features[k]`` the output of conv layer k after its LeakyReLU.

Topology choices (the paper's figure gives channel counts only): the 2D
encoder is ``residual block (conv3-IN-ReLU-conv3-IN + 1x1 skip) -> MaxPool2d(2)``
per entry of ``encoder_channels``; each decoder is one residual block at the
bottleneck width then ``ConvTranspose2d + IN + ReLU`` per entry of
``decoder_strides`` (k=4, p=1 for stride 2; k=3, p=1 for stride 1) with
``decoder_channels`` outputs, then the 1x1 head to D channels. The 3D U-Net
has ``Conv3d(k=4, s=2, p=1) + IN + ReLU`` downsampling modules,
``ConvTranspose3d(k=4, s=2, p=1) + IN + ReLU`` upsampling modules, each
upsampling output concatenated with the encoder volume of the same scale
(skip), and a final ``Conv3d(k=3)`` to 3 channels. Tile & connection: the
output of 3D module ``m`` (down 1, down 2, up 1, up 2) gets added the 2D
encoder feature (before pooling) of block ``(1, 2, 1, 0)``, average-pooled
to the module's H x W, mapped by a ``Conv2d(k=1)`` when the channel counts
differ, and tiled along depth.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from hairsketch.models.blocks import Residual2d
from hairsketch.models.config import O2V_TILE_SOURCE as _TILE_SOURCE
from hairsketch.models.config import O2VConfig

__all__ = ["O2VConfig", "O2VCritic", "O2VGenerator"]


def _decoder(cfg: O2VConfig) -> nn.Sequential:
    c = cfg.encoder_channels[-1]
    layers: list[nn.Module] = [Residual2d(c, c)]
    for s in cfg.decoder_strides:
        k = 4 if s == 2 else 3
        layers += [
            nn.ConvTranspose2d(c, cfg.decoder_channels, k, stride=s, padding=1),
            nn.InstanceNorm2d(cfg.decoder_channels, affine=True),
            nn.ReLU(inplace=True),
        ]
        c = cfg.decoder_channels
    layers.append(nn.Conv2d(c, cfg.depth, 1))
    return nn.Sequential(*layers)


def _block3d(c_in: int, c_out: int, transposed: bool) -> nn.Sequential:
    conv = nn.ConvTranspose3d if transposed else nn.Conv3d
    return nn.Sequential(
        conv(c_in, c_out, 4, stride=2, padding=1),
        nn.InstanceNorm3d(c_out, affine=True),
        nn.ReLU(inplace=True),
    )


class O2VGenerator(nn.Module):
    """2D encoder, three axis decoders, 3D U-Net with tile & connection.

    Shape: input ``(B, in_channels, S, S)``; output ``(B, 3, D, H, W)`` in
    [-1, 1] with ``(D, H, W) = (depth, volume_size, volume_size)``.
    """

    def __init__(self, config: O2VConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or O2VConfig()
        blocks, c = [], cfg.in_channels
        for out in cfg.encoder_channels:
            blocks.append(Residual2d(c, out))
            c = out
        self.encoder = nn.ModuleList(blocks)
        self.decoders = nn.ModuleList(_decoder(cfg) for _ in range(3))
        if not cfg.unet:
            return
        d1, d2 = cfg.unet_down
        u1, u2 = cfg.unet_up
        self.down = nn.ModuleList([_block3d(3, d1, False), _block3d(d1, d2, False)])
        self.up = nn.ModuleList([_block3d(d2, u1, True), _block3d(u1 + d1, u2, True)])
        self.head = nn.Conv3d(u2 + 3, 3, 3, padding=1)
        targets = (d1, d2, u1, u2)
        self.tile = nn.ModuleList(
            nn.Identity() if cfg.encoder_channels[src] == t else nn.Conv2d(cfg.encoder_channels[src], t, 1)
            for src, t in zip(_TILE_SOURCE, targets, strict=True)
        )

    def _tiled(self, m: int, feats2d: list[torch.Tensor], vol: torch.Tensor) -> torch.Tensor:
        f = feats2d[_TILE_SOURCE[m]]
        k = f.shape[-1] // vol.shape[-1]
        if k > 1:
            f = F.avg_pool2d(f, k)
        f = self.tile[m](f)
        return vol + f.unsqueeze(2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        s = cfg.image_size
        if x.ndim != 4 or tuple(x.shape[1:]) != (cfg.in_channels, s, s):
            raise ValueError(f"O2VGenerator: expected (B, {cfg.in_channels}, {s}, {s}), got {tuple(x.shape)}")
        feats2d, y = [], x
        for block in self.encoder:
            y = block(y)
            feats2d.append(y)
            y = F.max_pool2d(y, 2)
        vol = torch.stack([dec(y) for dec in self.decoders], dim=1)
        if not cfg.unet:
            return torch.tanh(vol)
        e1 = self._tiled(0, feats2d, self.down[0](vol))
        e2 = self._tiled(1, feats2d, self.down[1](e1))
        u1 = self._tiled(2, feats2d, self.up[0](e2))
        u2 = self._tiled(3, feats2d, self.up[1](torch.cat([u1, e1], 1)))
        return torch.tanh(self.head(torch.cat([u2, vol], 1)))


class O2VCritic(nn.Module):
    """Unconditional 3D WGAN-GP critic (Hair-GAN style, no normalization).

    Shape: input ``(B, 3, D, H, W)`` of the config's field size; output ``(B,)``.
    """

    def __init__(self, config: O2VConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or O2VConfig()
        layers, c = [], 3
        for out in cfg.critic_channels:
            layers.append(
                nn.Sequential(nn.Conv3d(c, out, 4, stride=2, padding=1), nn.LeakyReLU(cfg.critic_slope))
            )
            c = out
        self.convs = nn.ModuleList(layers)
        f = 2 ** len(cfg.critic_channels)
        self.linear = nn.Linear(c * (cfg.depth // f) * (cfg.volume_size // f) ** 2, 1)

    def forward(
        self, x: torch.Tensor, return_features: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, list[torch.Tensor]]:
        """Score ``(B,)``; with ``return_features`` also the list of
        ``1 + len(critic_channels)`` feature volumes (index 0 = ``x``)."""
        cfg = self.config
        shape = (3, cfg.depth, cfg.volume_size, cfg.volume_size)
        if x.ndim != 5 or tuple(x.shape[1:]) != shape:
            raise ValueError(f"O2VCritic: expected (B, {', '.join(map(str, shape))}), got {tuple(x.shape)}")
        feats = [x]
        for conv in self.convs:
            feats.append(conv(feats[-1]))
        score = self.linear(feats[-1].flatten(1)).squeeze(1)
        return (score, feats) if return_features else score
