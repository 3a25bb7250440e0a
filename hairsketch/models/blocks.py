"""Building blocks shared by the networks."""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["Residual2d"]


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
