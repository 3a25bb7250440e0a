"""V2VNet: rotated field + new 2D maps -> updated 3D orientation field (paper section 4.1),
and the Delanoy et al. (2018) 2D-only update network of the paper's ablation.

Conventions
-----------
* ``field`` : (B, 3, D, H, W) float, the rotated previous field R(Y) laid out
  as in :mod:`hairsketch.models.o2vnet` (components ``(x, y, z)`` world, ``d``
  toward the camera, ``h`` down, ``w`` along x; unit vectors in occupied
  cells, zero elsewhere). ``(D, H, W) = (depth, volume_size, volume_size)``.
* ``maps`` : (B, 3, S, S) float, S = ``image_size``: ``cat(Lambda*, D*)`` with
  channels ``(ox, oy, depth)`` exactly as the O2VNet generator input.
* Output ``(B, 3, D, H, W)`` in [-1, 1], the updated field Y*.
* Critic: the O2VNet critic, unchanged: ``O2VCritic(config.critic_config())``.

V2VGenerator topology
---------------------
2D guidance: ``Residual2d(3, g0) -> MaxPool2d(2) -> Residual2d(g0, g1) ->
MaxPool2d(2) -> Residual2d(g1, g2)`` (3 residual blocks, 2 downsamplings);
its features ``f_j`` (sides S, S/2, S/4) are the outputs of the blocks.

3D U-Net (V2V-PoseNet style), one level per entry of ``unet_channels``
``(c_0, ..., c_L)``: encoder level ``l`` is ``MaxPool3d(2)`` (for l > 0) then
``unet_blocks[l]`` ``Residual3d`` blocks (the first maps c_{l-1} -> c_l, level 0
takes the 3 field channels); decoder level ``l < L`` is ``ConvTranspose3d(k=2,
s=2) + IN + ReLU`` (c_{l+1} -> c_l), plus the encoder output of level ``l``
(additive skip), then ``unet_blocks[l]`` ``Residual3d`` blocks. The paper
preset has 12 residual blocks (24 convs) against O2VNet's 5 plain 3D convs.

Tile & connection: after every encoder and decoder level (2L + 1 stages) the
output volume of side ``s`` gets added the deepest 2D feature ``f_j`` whose
side is a multiple of ``s`` (average-pooled to s x s, mapped to the level's
channels by a ``Conv2d(k=1)`` unless they already match), tiled along depth.

Head: ``Conv3d(k=3)`` on ``cat(decoder output, field)``. With ``residual``
(default) it has 4 channels ``(u, g)`` and ``Y* = sigma(g) tanh(u) + (1 -
sigma(g)) clamp(R(Y), -1, 1)``: a per-voxel gated update, so keeping R(Y) (what
L_ori asks in the hidden voxels) is the easy default, the output stays in
[-1, 1], and neither branch saturates (``tanh(head + R(Y))`` turns a kept
unit component 1 into tanh(1) = 0.76 unless the head learns to add about 1.2;
``tanh(head + atanh(R(Y)))`` starts unit components where tanh has almost no
gradient). The gate's bias starts at ``gate_bias`` (sigma(-2) = 0.12: near
R(Y) at the start). Without ``residual``, ``Y* = tanh(head)``.

Delanoy2DGenerator topology
---------------------------
The maps are average-pooled to H x W; the input is ``cat(field.reshape(B, 3 *
D, H, W), maps)`` ((3 D + 3) channels; channel ``a * D + d`` is component ``a``
of depth slice ``d``), through the same U-Net with ``Residual2d`` blocks,
``MaxPool2d`` and ``ConvTranspose2d(k=2, s=2)``, then ``Conv2d(k=3)`` to 3 D
channels, ``tanh``, reshaped back to (B, 3, D, H, W).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from hairsketch.models.blocks import FastConv3d, Residual2d, Residual3d
from hairsketch.models.config import Delanoy2DConfig, V2VConfig

__all__ = ["Delanoy2DConfig", "Delanoy2DGenerator", "V2VConfig", "V2VGenerator"]

Guide = Callable[[int, torch.Tensor], torch.Tensor]


class _UNet(nn.Module):
    """Residual U-Net in 2 or 3 dims (module docstring); ``guide(stage, x)`` is
    applied after each of the 2L + 1 encoder and decoder levels."""

    def __init__(self, dim: int, c_in: int, channels: tuple[int, ...], blocks: tuple[int, ...]) -> None:
        super().__init__()
        res = Residual3d if dim == 3 else Residual2d
        deconv, norm = (
            (nn.ConvTranspose3d, nn.InstanceNorm3d) if dim == 3 else (nn.ConvTranspose2d, nn.InstanceNorm2d)
        )
        self.pool = F.max_pool3d if dim == 3 else F.max_pool2d
        self.enc = nn.ModuleList(
            nn.Sequential(res(c_prev, c), *(res(c) for _ in range(n - 1)))
            for c_prev, c, n in zip((c_in, *channels[:-1]), channels, blocks, strict=True)
        )
        top = len(channels) - 1
        self.up = nn.ModuleList(
            nn.Sequential(
                deconv(channels[lv + 1], channels[lv], 2, stride=2),
                norm(channels[lv], affine=True),
                nn.ReLU(),
            )
            for lv in range(top - 1, -1, -1)
        )
        self.dec = nn.ModuleList(
            nn.Sequential(*(res(channels[lv]) for _ in range(blocks[lv]))) for lv in range(top - 1, -1, -1)
        )
        self.stage_levels = (*range(top + 1), *range(top - 1, -1, -1))

    def forward(self, x: torch.Tensor, guide: Guide | None = None) -> torch.Tensor:
        skips, stage = [], 0
        for lv, enc in enumerate(self.enc):
            x = enc(self.pool(x, 2) if lv else x)
            x = guide(stage, x) if guide else x
            skips.append(x)
            stage += 1
        for up, dec, skip in zip(self.up, self.dec, reversed(skips[:-1]), strict=True):
            x = dec(up(x) + skip)
            x = guide(stage, x) if guide else x
            stage += 1
        return x


def _check_inputs(name: str, cfg, field: torch.Tensor, maps: torch.Tensor) -> None:
    f_shape, m_shape = cfg.field_shape, cfg.maps_shape
    if field.ndim != 5 or tuple(field.shape[1:]) != f_shape:
        raise ValueError(
            f"{name}: field must be (B, {', '.join(map(str, f_shape))}), got {tuple(field.shape)}"
        )
    if maps.ndim != 4 or tuple(maps.shape[1:]) != m_shape or maps.shape[0] != field.shape[0]:
        raise ValueError(
            f"{name}: maps must be ({field.shape[0]}, {', '.join(map(str, m_shape))}), "
            f"got {tuple(maps.shape)}"
        )


class V2VGenerator(nn.Module):
    """2D guidance branch + 3D residual U-Net with tile & connection.

    Shape: ``forward(field (B, 3, D, H, W), maps (B, map_channels, S, S))``
    -> (B, 3, D, H, W) in [-1, 1].
    """

    def __init__(self, config: V2VConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or V2VConfig()
        chans = (cfg.map_channels, *cfg.guide_channels)
        self.guide = nn.ModuleList(Residual2d(a, b) for a, b in zip(chans[:-1], chans[1:], strict=True))
        self.unet = _UNet(3, 3, cfg.unet_channels, cfg.unet_blocks)
        sides = [cfg.image_size // 2**j for j in range(3)]
        # Deepest 2D feature whose side is a multiple of the level's side (j = 0 always is).
        self.tile_source = tuple(
            max(j for j, s in enumerate(sides) if s % (cfg.volume_size // 2**lv) == 0)
            for lv in range(len(cfg.unet_channels))
        )
        tiles = []
        for lv in self.unet.stage_levels:
            c_src, c = cfg.guide_channels[self.tile_source[lv]], cfg.unet_channels[lv]
            tiles.append(nn.Identity() if c_src == c else nn.Conv2d(c_src, c, 1))
        self.tile = nn.ModuleList(tiles)
        self.head = FastConv3d(cfg.unet_channels[0] + 3, 4 if cfg.residual else 3, 3, padding=1)
        if cfg.residual:
            with torch.no_grad():
                self.head.bias[3] = cfg.gate_bias

    def forward(self, field: torch.Tensor, maps: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        _check_inputs("V2VGenerator", cfg, field, maps)
        feats2d, y = [], maps
        for j, block in enumerate(self.guide):
            y = block(F.max_pool2d(y, 2) if j else y)
            feats2d.append(y)

        def tiled(stage: int, vol: torch.Tensor) -> torch.Tensor:
            f = feats2d[self.tile_source[self.unet.stage_levels[stage]]]
            k = f.shape[-1] // vol.shape[-1]
            f = self.tile[stage](F.avg_pool2d(f, k) if k > 1 else f)
            return vol + f.unsqueeze(2)

        out = self.head(torch.cat([self.unet(field, tiled), field], 1))
        if not cfg.residual:
            return torch.tanh(out)
        gate = torch.sigmoid(out[:, 3:])
        return gate * torch.tanh(out[:, :3]) + (1 - gate) * field.clamp(-1.0, 1.0)


class Delanoy2DGenerator(nn.Module):
    """Depth slices as channels + maps through a 2D-only residual U-Net.

    Shape: as :class:`V2VGenerator`.
    """

    def __init__(self, config: Delanoy2DConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or Delanoy2DConfig()
        c_in = 3 * cfg.depth + cfg.map_channels
        self.unet = _UNet(2, c_in, cfg.unet_channels, cfg.unet_blocks)
        self.head = nn.Conv2d(cfg.unet_channels[0], 3 * cfg.depth, 3, padding=1)

    def forward(self, field: torch.Tensor, maps: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        _check_inputs("Delanoy2DGenerator", cfg, field, maps)
        b, v = field.shape[0], cfg.volume_size
        k = cfg.image_size // v
        x = torch.cat([field.reshape(b, 3 * cfg.depth, v, v), F.avg_pool2d(maps, k) if k > 1 else maps], 1)
        return torch.tanh(self.head(self.unet(x))).reshape(b, 3, cfg.depth, v, v)
