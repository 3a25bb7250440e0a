"""Building blocks shared by the networks."""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["FastConv3d", "Residual2d", "Residual3d"]


class Residual2d(nn.Module):
    """conv3-IN-ReLU-conv3-IN plus a skip (identity, or a 1x1 conv when the channels change)."""

    def __init__(self, c_in: int, c_out: int | None = None) -> None:
        super().__init__()
        c_out = c_in if c_out is None else c_out
        self.body = nn.Sequential(
            nn.Conv2d(c_in, c_out, 3, padding=1),
            nn.InstanceNorm2d(c_out, affine=True),
            nn.ReLU(inplace=True),
            nn.Conv2d(c_out, c_out, 3, padding=1),
            nn.InstanceNorm2d(c_out, affine=True),
        )
        self.skip = nn.Identity() if c_in == c_out else nn.Conv2d(c_in, c_out, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.skip(x) + self.body(x)


class FastConv3d(nn.Conv3d):
    """``nn.Conv3d`` (same parameters and state dict) that takes the oneDNN
    kernel for CPU float32 inputs at any size: PyTorch sends 3D inputs with
    ``B * C * D * H <= 20480`` (a 2D heuristic) to a native kernel that is
    2-3x slower at batch 1. Other devices and dtypes use ``nn.Conv3d``."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if (
            x.device.type != "cpu"
            or x.dtype != torch.float32
            or self.padding_mode != "zeros"
            or isinstance(self.padding, str)
            or not torch.backends.mkldnn.is_available()
            or not torch.backends.mkldnn.enabled
        ):
            return super().forward(x)
        return torch.mkldnn_convolution(
            x.contiguous(), self.weight, self.bias, self.padding, self.stride, self.dilation, self.groups
        )


class Residual3d(nn.Module):
    """The 3D twin of :class:`Residual2d`: conv3-IN-ReLU-conv3-IN plus a skip."""

    def __init__(self, c_in: int, c_out: int | None = None) -> None:
        super().__init__()
        c_out = c_in if c_out is None else c_out
        self.body = nn.Sequential(
            FastConv3d(c_in, c_out, 3, padding=1),
            nn.InstanceNorm3d(c_out, affine=True),
            nn.ReLU(inplace=True),
            FastConv3d(c_out, c_out, 3, padding=1),
            nn.InstanceNorm3d(c_out, affine=True),
        )
        self.skip = nn.Identity() if c_in == c_out else FastConv3d(c_in, c_out, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.skip(x) + self.body(x)
