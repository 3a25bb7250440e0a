"""V2VNet's and the Delanoy-style 2D update's forward passes in numpy, for inference without torch.

The twins of :class:`~hairsketch.models.v2vnet.V2VGenerator` and
:class:`~hairsketch.models.v2vnet.Delanoy2DGenerator` (that module's docstring gives
the topology), built as :mod:`hairsketch.models.np_forward` builds S2ONet and
O2VNet: the same configs, the same state dict keys checked strictly, one sample
without a batch axis: ``self(field (3, D, H, W), maps (3, S, S)) -> (3, D, H, W)``.
"""

from __future__ import annotations

import numpy as np

from hairsketch.models.config import Delanoy2DConfig, V2VConfig
from hairsketch.models.np_forward import _Weights, conv_transpose, one_blas_thread

__all__ = ["NpDelanoy2D", "NpV2V"]


def _pool(x: np.ndarray, k: int, how) -> np.ndarray:
    """(C, *S) -> (C, *S // k) by ``how`` (np.max, np.mean) over k-cubes (2D or 3D)."""
    c, *s = x.shape
    x = x[(slice(None), *(slice(0, n // k * k) for n in s))]
    shape = [c]
    for n in s:
        shape += [n // k, k]
    return how(x.reshape(shape), axis=tuple(range(2, 2 * len(s) + 1, 2)))


class _UNet:
    """The V2V-PoseNet-style U-Net of ``v2vnet._UNet`` (``nd`` = 3, or 2 for the Delanoy update)."""

    def __init__(self, w: _Weights, key: str, nd: int, c_in: int, channels, blocks):
        self.enc = []
        for lv, (c_prev, c, n) in enumerate(zip((c_in, *channels[:-1]), channels, blocks, strict=True)):
            cs = [c_prev] + [c] * (n - 1)
            self.enc.append([w.residual(f"{key}.enc.{lv}.{j}", a, c, nd) for j, a in enumerate(cs)])
        top = len(channels) - 1
        self.up, self.dec = [], []
        for i, lv in enumerate(range(top - 1, -1, -1)):
            kw, bw = f"{key}.up.{i}.0.weight", f"{key}.up.{i}.0.bias"
            wt = w.get(kw, (channels[lv + 1], channels[lv], *[2] * nd))
            bt = w.get(bw, (channels[lv],))
            norm = w.norm(f"{key}.up.{i}.1", channels[lv])
            self.up.append(
                lambda x, wt=wt, bt=bt, norm=norm: np.maximum(norm(conv_transpose(x, wt, bt, 2, 0)), 0)
            )
            self.dec.append(
                [w.residual(f"{key}.dec.{i}.{j}", channels[lv], channels[lv], nd) for j in range(blocks[lv])]
            )
        self.stage_levels = (*range(top + 1), *range(top - 1, -1, -1))

    def __call__(self, x: np.ndarray, guide=None) -> np.ndarray:
        skips, stage = [], 0
        for lv, enc in enumerate(self.enc):
            x = _pool(x, 2, np.max) if lv else x
            for block in enc:
                x = block(x)
            x = guide(stage, x) if guide else x
            skips.append(x)
            stage += 1
        for up, dec, skip in zip(self.up, self.dec, reversed(skips[:-1]), strict=True):
            x = up(x) + skip
            for block in dec:
                x = block(x)
            x = guide(stage, x) if guide else x
            stage += 1
        return x


def _check(name: str, cfg, field: np.ndarray, maps: np.ndarray) -> None:
    f_shape, m_shape = cfg.field_shape, cfg.maps_shape
    if field.shape != f_shape or maps.shape != m_shape:
        raise ValueError(
            f"{name}: expected a {f_shape} field and {m_shape} maps, got {field.shape}, {maps.shape}"
        )


class NpV2V:
    """V2VNet's generator in numpy (the gated residual update, or ``tanh`` of the head)."""

    backend, update = "numpy", True

    def __init__(self, config: V2VConfig, state: dict[str, np.ndarray], path: str = "<weights>"):
        self.config = cfg = config
        w = _Weights(state, path, "V2VGenerator")
        chans = (cfg.map_channels, *cfg.guide_channels)
        self.guide = [
            w.residual(f"guide.{j}", a, b) for j, (a, b) in enumerate(zip(chans[:-1], chans[1:], strict=True))
        ]
        self.unet = _UNet(w, "unet", 3, 3, cfg.unet_channels, cfg.unet_blocks)
        sides = [cfg.image_size // 2**j for j in range(3)]
        self.tile_source = tuple(
            max(j for j, s in enumerate(sides) if s % (cfg.volume_size // 2**lv) == 0)
            for lv in range(len(cfg.unet_channels))
        )
        self.tile = []
        for stage, lv in enumerate(self.unet.stage_levels):
            c_src, c = cfg.guide_channels[self.tile_source[lv]], cfg.unet_channels[lv]
            self.tile.append((lambda x: x) if c_src == c else w.conv(f"tile.{stage}", c_src, c, 1, 2))
        self.head = w.conv("head", cfg.unet_channels[0] + 3, 4 if cfg.residual else 3, 3, 3, pad=1)
        w.done()

    def __call__(self, field: np.ndarray, maps: np.ndarray) -> np.ndarray:
        field, maps = (np.ascontiguousarray(a, np.float32) for a in (field, maps))
        _check("NpV2V", self.config, field, maps)
        with one_blas_thread():
            return self._forward(field, maps)

    def _forward(self, field: np.ndarray, maps: np.ndarray) -> np.ndarray:
        feats2d, y = [], maps
        for j, block in enumerate(self.guide):
            y = block(_pool(y, 2, np.max) if j else y)
            feats2d.append(y)

        def tiled(stage: int, vol: np.ndarray) -> np.ndarray:
            f = feats2d[self.tile_source[self.unet.stage_levels[stage]]]
            k = f.shape[-1] // vol.shape[-1]
            return vol + self.tile[stage](_pool(f, k, np.mean) if k > 1 else f)[:, None]

        out = self.head(np.concatenate([self.unet(field, tiled), field]))
        if not self.config.residual:
            return np.tanh(out)
        gate = 1.0 / (1.0 + np.exp(-out[3:]))
        return (gate * np.tanh(out[:3]) + (1 - gate) * np.clip(field, -1.0, 1.0)).astype(np.float32)


class NpDelanoy2D:
    """The Delanoy-style 2D-only update in numpy: the field's depth slices as channels."""

    backend, update = "numpy", True

    def __init__(self, config: Delanoy2DConfig, state: dict[str, np.ndarray], path: str = "<weights>"):
        self.config = cfg = config
        w = _Weights(state, path, "Delanoy2DGenerator")
        self.unet = _UNet(w, "unet", 2, 3 * cfg.depth + cfg.map_channels, cfg.unet_channels, cfg.unet_blocks)
        self.head = w.conv("head", cfg.unet_channels[0], 3 * cfg.depth, 3, 2, pad=1)
        w.done()

    def __call__(self, field: np.ndarray, maps: np.ndarray) -> np.ndarray:
        cfg = self.config
        field, maps = (np.ascontiguousarray(a, np.float32) for a in (field, maps))
        _check("NpDelanoy2D", cfg, field, maps)
        v, k = cfg.volume_size, cfg.image_size // cfg.volume_size
        x = np.concatenate([field.reshape(3 * cfg.depth, v, v), _pool(maps, k, np.mean) if k > 1 else maps])
        with one_blas_thread():
            return np.tanh(self.head(self.unet(x))).reshape(3, cfg.depth, v, v)
