"""The networks' sizes and the weights error, without torch.

:class:`S2OConfig` (S2ONet, :mod:`hairsketch.models.s2onet`) and :class:`O2VConfig`
(O2VNet, :mod:`hairsketch.models.o2vnet`), :class:`V2VConfig` and :class:`Delanoy2DConfig`
(:mod:`hairsketch.models.v2vnet`) live here so that the numpy inference
(:mod:`hairsketch.models.np_forward`) builds the shipped networks from the same
presets without importing torch; the network modules re-export them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

__all__ = ["O2V_TILE_SOURCE", "Delanoy2DConfig", "O2VConfig", "S2OConfig", "V2VConfig", "WeightsError"]

#: O2VNet's tile & connection: the 2D encoder block whose feature is added to the output of
#: 3D module m (down 1, down 2, up 1, up 2), see :mod:`hairsketch.models.o2vnet`.
O2V_TILE_SOURCE = (1, 2, 1, 0)


class WeightsError(ValueError):
    """A weights file is missing, unreadable or does not fit the model."""


@dataclass(frozen=True)
class S2OConfig:
    """Sizes of the S2ONet generator and critic."""

    in_channels: int = 3
    """Generator input channels: sketch orientation (2) + hair mask (1)."""
    out_channels: int = 2
    """Generator output channels: the 2D orientation (x, y)."""
    mask_channel: int = 2
    """Index of the binary mask channel in the generator input."""
    image_size: int = 128
    """Side of the square input image in pixels (the critic's linear layer
    depends on it)."""
    down_channels: tuple[int, ...] = (32, 64, 128)
    """Output channels of the stride-2 downsampling conv modules."""
    n_residual: int = 8
    """Number of residual blocks at the bottleneck."""
    up_channels: tuple[int, ...] = (64, 32, 16)
    """Output channels of the stride-2 transposed-conv upsampling modules."""
    critic_channels: tuple[int, ...] = (64, 128, 256, 512)
    """Output channels of the critic's stride-2 conv layers."""
    critic_slope: float = 0.2
    """Negative slope of the critic's LeakyReLU."""
    residual: bool = False
    """Predict a correction to the strokes' diffusion (input channels 3, 4) with a
    full-resolution path, and copy the strokes at stroke pixels (module docstring)."""
    full_res_channels: int = 8
    """Channels of the residual variant's full-resolution path."""

    def __post_init__(self) -> None:
        if self.in_channels < 1 or self.out_channels < 1:
            raise ValueError("S2OConfig: channel counts must be positive")
        if not 0 <= self.mask_channel < self.in_channels:
            raise ValueError(f"S2OConfig: mask_channel {self.mask_channel} is not an input channel")
        if not self.down_channels or len(self.down_channels) != len(self.up_channels):
            raise ValueError("S2OConfig: down_channels and up_channels must be non-empty and of equal length")
        if not self.critic_channels or self.n_residual < 0:
            raise ValueError("S2OConfig: bad critic_channels or n_residual")
        if self.residual and self.in_channels != 5:
            raise ValueError(
                "S2OConfig: the residual variant takes 5 input channels (sketch, mask, diffusion)"
            )
        sizes = (*self.down_channels, *self.up_channels, *self.critic_channels)
        if min(sizes) < 1:
            raise ValueError("S2OConfig: channel counts must be positive")
        factor = 2 ** max(len(self.down_channels), len(self.critic_channels))
        if self.image_size < factor or self.image_size % factor:
            raise ValueError(f"S2OConfig: image_size {self.image_size} must be a multiple of {factor}")

    @classmethod
    def paper(cls) -> S2OConfig:
        """The sizes of the paper (Fig. S2DNet): 128 px, 8 residual blocks."""
        return cls()

    @classmethod
    def cpu(cls) -> S2OConfig:
        """Same topology, half the channels and 6 residual blocks, for fast
        interactive inference on a CPU."""
        return cls(
            down_channels=(16, 32, 64),
            n_residual=6,
            up_channels=(32, 16, 8),
            critic_channels=(32, 64, 128, 256),
        )

    @classmethod
    def tiny(cls) -> S2OConfig:
        """Very small network on 32 px images, for tests."""
        return cls(
            image_size=32,
            down_channels=(4, 8, 8),
            n_residual=2,
            up_channels=(8, 4, 4),
            critic_channels=(4, 8, 8, 8),
        )

    def with_residual(self) -> S2OConfig:
        """The same sizes as the residual variant: diffusion in, strokes copied out."""
        return replace(self, residual=True, in_channels=5)


@dataclass(frozen=True)
class O2VConfig:
    """Sizes of the O2VNet generator and critic."""

    in_channels: int = 3
    """Generator input channels: 2D orientation (2) + bust depth (1)."""
    image_size: int = 128
    """Side of the square input image in pixels."""
    volume_size: int = 128
    """H = W of the output field (128 full, 64 half resolution)."""
    depth: int = 96
    """D of the output field (96 full, 48 half resolution)."""
    encoder_channels: tuple[int, int, int] = (16, 32, 64)
    """Output channels of the 2D encoder's residual blocks (each then max-pooled)."""
    decoder_channels: int = 128
    """Output channels of every transposed conv of the three axis decoders."""
    decoder_strides: tuple[int, ...] = (2, 2, 2)
    """Strides of the decoders' transposed convs (1 or 2)."""
    unet_down: tuple[int, int] = (32, 64)
    """Output channels of the 3D U-Net's two downsampling modules."""
    unet_up: tuple[int, int] = (32, 16)
    """Output channels of the 3D U-Net's two upsampling modules."""
    critic_channels: tuple[int, ...] = (32, 64, 128, 256)
    """Output channels of the critic's stride-2 Conv3d layers."""
    critic_slope: float = 0.2
    """Negative slope of the critic's LeakyReLU."""
    unet: bool = True
    """With False, the 3D U-Net is left out and the field is ``tanh`` of the
    stacked decoder outputs: the Hair-GAN-style 2D-only ablation."""

    def __post_init__(self) -> None:
        chans = (*self.encoder_channels, self.decoder_channels, *self.unet_down, *self.unet_up)
        if len(self.encoder_channels) != 3 or len(self.unet_down) != 2 or len(self.unet_up) != 2:
            raise ValueError("O2VConfig: need 3 encoder_channels, 2 unet_down and 2 unet_up")
        if min(chans) < 1 or not self.critic_channels or min(self.critic_channels) < 1:
            raise ValueError("O2VConfig: channel counts must be positive")
        if not self.decoder_strides or any(s not in (1, 2) for s in self.decoder_strides):
            raise ValueError("O2VConfig: decoder_strides must be non-empty, each 1 or 2")
        bottleneck = self.image_size / 2 ** len(self.encoder_channels)
        if bottleneck != int(bottleneck) or bottleneck * math.prod(self.decoder_strides) != self.volume_size:
            raise ValueError(
                f"O2VConfig: image_size {self.image_size} / 8 * prod(decoder_strides) must equal "
                f"volume_size {self.volume_size}"
            )
        if self.image_size % self.volume_size:
            raise ValueError("O2VConfig: image_size must be a multiple of volume_size")
        factor = 2 ** max(2, len(self.critic_channels))
        if self.volume_size % factor or self.depth % factor:
            raise ValueError(f"O2VConfig: volume_size and depth must be multiples of {factor}")

    @classmethod
    def paper(cls) -> O2VConfig:
        """The paper's sizes: 128 px in, 96 x 128 x 128 field out."""
        return cls()

    @classmethod
    def cpu(cls) -> O2VConfig:
        """Same topology, half-resolution 48 x 64 x 64 field from 128 px,
        narrower channels (the last decoder deconv has stride 1)."""
        return cls(
            volume_size=64,
            depth=48,
            decoder_channels=32,
            decoder_strides=(2, 2, 1),
            encoder_channels=(8, 16, 32),
            unet_down=(16, 32),
            unet_up=(16, 8),
            critic_channels=(16, 32, 64, 128),
        )

    @classmethod
    def tiny(cls) -> O2VConfig:
        """Very small network: 32 px in, 16 x 16 x 16 field out, for tests."""
        return cls(
            image_size=32,
            volume_size=16,
            depth=16,
            encoder_channels=(4, 8, 8),
            decoder_channels=8,
            decoder_strides=(2, 2, 1),
            unet_down=(4, 8),
            unet_up=(4, 4),
            critic_channels=(4, 8, 8, 8),
        )


def _check_sizes(name: str, cfg, channels: tuple[int, ...]) -> None:
    if len(cfg.unet_channels) < 1 or len(cfg.unet_blocks) != len(cfg.unet_channels):
        raise ValueError(f"{name}: unet_blocks must have one entry per unet_channels entry")
    if (
        min(channels) < 1
        or min(cfg.unet_blocks) < 1
        or not cfg.critic_channels
        or min(cfg.critic_channels) < 1
    ):
        raise ValueError(f"{name}: channel and block counts must be positive")
    if cfg.image_size < 1 or cfg.volume_size < 1 or cfg.image_size % cfg.volume_size:
        raise ValueError(
            f"{name}: image_size {cfg.image_size} must be a multiple of volume_size {cfg.volume_size}"
        )
    factor = 2 ** max(2, len(cfg.unet_channels) - 1, len(cfg.critic_channels))
    if cfg.volume_size % factor or cfg.depth % factor:
        raise ValueError(f"{name}: volume_size and depth must be multiples of {factor}")


def _critic_config(cfg) -> O2VConfig:
    # Only the critic's fields matter; image_size = volume_size keeps O2VConfig's checks happy.
    return O2VConfig(
        image_size=cfg.volume_size,
        volume_size=cfg.volume_size,
        depth=cfg.depth,
        critic_channels=cfg.critic_channels,
        critic_slope=cfg.critic_slope,
    )


class _UpdateShapes:
    """The input and output shapes of an update network's config (V2VNet, the 2D update)."""

    @property
    def field_shape(self) -> tuple[int, int, int, int]:
        """(3, D, H, W) of the field in and out, one sample."""
        return (3, self.depth, self.volume_size, self.volume_size)

    @property
    def maps_shape(self) -> tuple[int, int, int]:
        """(map_channels, S, S) of the 2D maps in, one sample."""
        return (self.map_channels, self.image_size, self.image_size)


@dataclass(frozen=True)
class V2VConfig(_UpdateShapes):
    """Sizes of the V2VNet generator (and of its O2VNet-style critic)."""

    map_channels: int = 3
    """2D input channels: orientation Lambda* (2) + bust depth D* (1)."""
    image_size: int = 128
    """Side of the square 2D maps in pixels."""
    volume_size: int = 128
    """H = W of the input and output fields (128 full, 64 half resolution)."""
    depth: int = 96
    """D of the input and output fields (96 full, 48 half resolution)."""
    guide_channels: tuple[int, int, int] = (16, 32, 64)
    """Output channels of the three 2D guidance residual blocks."""
    unet_channels: tuple[int, ...] = (16, 32, 64, 128)
    """Channels of the 3D U-Net levels, full field size first; L + 1 entries, L downsamplings."""
    unet_blocks: tuple[int, ...] = (1, 2, 2, 2)
    """Residual3d blocks per U-Net level (encoder and decoder each; the last level is the bottleneck)."""
    residual: bool = True
    """Gated update of R(Y) (module docstring); False: a plain tanh head."""
    gate_bias: float = -2.0
    """Initial bias of the update gate's logit (with ``residual``)."""
    critic_channels: tuple[int, ...] = (32, 64, 128, 256)
    """Output channels of the critic's stride-2 Conv3d layers (as O2VConfig)."""
    critic_slope: float = 0.2
    """Negative slope of the critic's LeakyReLU."""

    def __post_init__(self) -> None:
        if len(self.guide_channels) != 3:
            raise ValueError("V2VConfig: need 3 guide_channels (3 residual blocks, 2 downsamplings)")
        _check_sizes("V2VConfig", self, (self.map_channels, *self.guide_channels, *self.unet_channels))
        if self.image_size % 4:
            raise ValueError(f"V2VConfig: image_size {self.image_size} must be a multiple of 4")

    def critic_config(self) -> O2VConfig:
        """The O2VNet critic config for this field size: ``O2VCritic(cfg.critic_config())``."""
        return _critic_config(self)

    @classmethod
    def paper(cls) -> V2VConfig:
        """The paper's sizes: 96 x 128 x 128 field and 128 px maps in, field out."""
        return cls()

    @classmethod
    def cpu(cls) -> V2VConfig:
        """Half-resolution 48 x 64 x 64 field with 128 px maps, narrow channels."""
        return cls(
            volume_size=64,
            depth=48,
            guide_channels=(8, 16, 32),
            unet_channels=(8, 16, 32, 32),
            unet_blocks=(1, 1, 2, 2),
            critic_channels=(16, 32, 64, 128),
        )

    @classmethod
    def tiny(cls) -> V2VConfig:
        """Very small network: 16 x 16 x 16 field, 32 px maps, for tests."""
        return cls(
            image_size=32,
            volume_size=16,
            depth=16,
            guide_channels=(4, 8, 8),
            unet_channels=(4, 8, 8),
            unet_blocks=(1, 1, 1),
            critic_channels=(4, 8, 8, 8),
        )


@dataclass(frozen=True)
class Delanoy2DConfig(_UpdateShapes):
    """Sizes of the 2D-only update network (Delanoy et al. 2018) of the V2VNet ablation."""

    map_channels: int = 3
    """2D input channels: orientation Lambda* (2) + bust depth D* (1)."""
    image_size: int = 128
    """Side of the square 2D maps in pixels (average-pooled to volume_size)."""
    volume_size: int = 128
    """H = W of the input and output fields."""
    depth: int = 96
    """D of the fields; the network sees 3 * depth slice channels."""
    unet_channels: tuple[int, ...] = (64, 128, 128, 128)
    """Channels of the 2D U-Net levels, full size first (sized near V2VNet's parameter count)."""
    unet_blocks: tuple[int, ...] = (1, 2, 2, 2)
    """Residual2d blocks per U-Net level (encoder and decoder each)."""
    critic_channels: tuple[int, ...] = (32, 64, 128, 256)
    """Output channels of the critic's stride-2 Conv3d layers (as O2VConfig)."""
    critic_slope: float = 0.2
    """Negative slope of the critic's LeakyReLU."""

    def __post_init__(self) -> None:
        _check_sizes("Delanoy2DConfig", self, (self.map_channels, *self.unet_channels))

    def critic_config(self) -> O2VConfig:
        """The O2VNet critic config for this field size."""
        return _critic_config(self)

    @classmethod
    def paper(cls) -> Delanoy2DConfig:
        """The paper's sizes: 96 x 128 x 128 field and 128 px maps."""
        return cls()

    @classmethod
    def cpu(cls) -> Delanoy2DConfig:
        """Half-resolution 48 x 64 x 64 field with 128 px maps."""
        return cls(
            volume_size=64,
            depth=48,
            unet_channels=(32, 32, 48, 48),
            unet_blocks=(1, 1, 2, 2),
            critic_channels=(16, 32, 64, 128),
        )

    @classmethod
    def tiny(cls) -> Delanoy2DConfig:
        """Very small network: 16 x 16 x 16 field, 32 px maps, for tests."""
        return cls(
            image_size=32,
            volume_size=16,
            depth=16,
            unet_channels=(16, 16, 16),
            unet_blocks=(1, 1, 1),
            critic_channels=(4, 8, 8, 8),
        )
