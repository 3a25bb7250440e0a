"""S2ONet's and O2VNet's forward passes in numpy, for inference without torch (V2VNet's: np_v2v).

The same networks as :class:`~hairsketch.models.s2onet.S2OGenerator` and
:class:`~hairsketch.models.o2vnet.O2VGenerator` (their module docstrings give the
topology), built from the same configs (:mod:`hairsketch.models.config`) and the
same state dict keys (read by :func:`~hairsketch.models.np_weights.read_state_dict`),
checked strictly as ``load_state_dict(strict=True)`` checks them. Samples have no
batch axis: S2ONet ``(in_channels, S, S) -> (2, S, S)``, O2VNet ``(3, S, S) ->
(3, D, H, W)``, float32 throughout.

Convolutions gather the input under each kernel offset (strided views) into
columns and multiply by the weights (BLAS), a group of offsets at a time so the
columns stay under :data:`COLUMN_BYTES`; transposed convolutions multiply first
and scatter-add each offset's product into the strided output. Instance norm
uses float64 statistics (eps 1e-5, biased variance, as torch's). A forward pass runs
with one BLAS thread (:func:`one_blas_thread`): its products are small, and OpenBLAS's
second thread made S2ONet 10x slower on two busy cores (0.41 s against 0.034 s).
"""

from __future__ import annotations

import ctypes
import math
from contextlib import contextmanager
from dataclasses import replace
from functools import lru_cache

import numpy as np

from hairsketch.core.field import OCCUPIED
from hairsketch.models.config import O2V_TILE_SOURCE, O2VConfig, S2OConfig, WeightsError

__all__ = [
    "COLUMN_BYTES",
    "NpO2V",
    "NpS2O",
    "conv",
    "conv_transpose",
    "instance_norm",
    "np_generator",
    "one_blas_thread",
]

#: The most bytes of gathered columns (or of a transposed conv's products) held at once.
COLUMN_BYTES = 1 << 25


@lru_cache(maxsize=1)
def _openblas():
    """(get, set) of the thread count of the OpenBLAS that numpy loaded, or None (another BLAS,
    or not found: then nothing is changed)."""
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.lower() and ".so" in line}
        for lib in sorted(libs, key=lambda name: ("numpy" not in name, name)):  # numpy's own first
            dll = ctypes.CDLL(lib)
            for pre, suf in (("scipy_openblas", "64_"), ("scipy_openblas", ""), ("openblas", "")):
                get = getattr(dll, f"{pre}_get_num_threads{suf}", None)
                put = getattr(dll, f"{pre}_set_num_threads{suf}", None)
                if get is not None and put is not None:
                    get.restype, put.argtypes = ctypes.c_int, [ctypes.c_int]
                    return get, put
    except OSError:
        pass
    return None


@contextmanager
def one_blas_thread():
    """numpy's OpenBLAS on one thread inside the block (restored after; a no-op elsewhere)."""
    blas = _openblas()
    before = blas[0]() if blas else 1
    if blas and before != 1:
        blas[1](1)
    try:
        yield
    finally:
        if blas and before != 1:
            blas[1](before)


def _at(offset: tuple[int, ...], size, stride: int = 1) -> tuple[slice, ...]:
    """The index of the ``size`` cells from ``offset`` every ``stride``, all channels kept."""
    return (
        slice(None),
        *(slice(i, i + stride * (m - 1) + 1, stride) for i, m in zip(offset, size, strict=True)),
    )


def conv(x: np.ndarray, w: np.ndarray, b: np.ndarray | None, stride: int = 1, pad: int = 0) -> np.ndarray:
    """torch's ``ConvNd`` (zero padding) on one sample: x (Cin, *S), w (Cout, Cin, *K), b (Cout,)
    -> (Cout, *So) with ``So = (S + 2 pad - K) // stride + 1``."""
    c_out, c_in, *k = w.shape
    if pad:
        x = np.pad(x, [(0, 0)] + [(pad, pad)] * len(k))
    so = [(n - kk) // stride + 1 for n, kk in zip(x.shape[1:], k, strict=True)]
    n = math.prod(so)
    offsets = list(np.ndindex(*k))
    wk = w.reshape(c_out, c_in, len(offsets))
    if stride == 1 and c_out < c_in:  # fewer outputs than inputs: multiply first, then shift and add
        return _conv_shift_add(x, wk, b, offsets, so)
    g = max(1, min(len(offsets), COLUMN_BYTES // (4 * c_in * n)))
    cols = np.empty((g, c_in, *so), np.float32)
    out = None
    for a in range(0, len(offsets), g):
        group = offsets[a : a + g]
        for j, o in enumerate(group):
            cols[j] = x[_at(o, so, stride)]
        wg = wk[:, :, a : a + len(group)].transpose(0, 2, 1).reshape(c_out, len(group) * c_in)
        part = wg @ cols[: len(group)].reshape(len(group) * c_in, n)
        out = part if out is None else np.add(out, part, out=out)
    if b is not None:
        out += b[:, None]
    return out.reshape(c_out, *so)


def _conv_shift_add(x, wk, b, offsets, so) -> np.ndarray:
    """A stride-1 conv as the sum over kernel offsets of (W_k @ x) shifted: it moves Cout
    values per offset and pixel instead of gathering Cin. x (Cin, *P) padded, wk (Cout, Cin, K)."""
    c_out, c_in, _ = wk.shape
    xf = x.reshape(c_in, -1)
    out = np.zeros((c_out, *so), np.float32)
    g = max(1, min(len(offsets), COLUMN_BYTES // (4 * c_out * xf.shape[1])))
    for a in range(0, len(offsets), g):
        group = offsets[a : a + g]
        wg = wk[:, :, a : a + len(group)].transpose(2, 0, 1).reshape(len(group) * c_out, c_in)
        part = (wg @ xf).reshape(len(group), c_out, *x.shape[1:])
        for j, o in enumerate(group):
            out += part[j][_at(o, so)]
    if b is not None:
        out += b.reshape(-1, *[1] * len(so))
    return out


def conv_transpose(x: np.ndarray, w: np.ndarray, b: np.ndarray | None, stride: int, pad: int) -> np.ndarray:
    """torch's ``ConvTransposeNd`` on one sample: x (Cin, *S), w (Cin, Cout, *K), b (Cout,)
    -> (Cout, *So) with ``So = (S - 1) * stride - 2 pad + K``."""
    c_in, c_out, *k = w.shape
    s = x.shape[1:]
    n = math.prod(s)
    full = np.zeros((c_out, *((m - 1) * stride + kk for m, kk in zip(s, k, strict=True))), np.float32)
    xf = x.reshape(c_in, n)
    offsets = list(np.ndindex(*k))
    wk = w.reshape(c_in, c_out, len(offsets))
    g = max(1, min(len(offsets), COLUMN_BYTES // (4 * c_out * n)))
    for a in range(0, len(offsets), g):
        group = offsets[a : a + g]
        wg = wk[:, :, a : a + len(group)].transpose(2, 1, 0).reshape(len(group) * c_out, c_in)
        part = (wg @ xf).reshape(len(group), c_out, *s)
        for j, o in enumerate(group):
            full[_at(o, s, stride)] += part[j]
    out = full[(slice(None), *(slice(pad, m - pad) for m in full.shape[1:]))]
    return out + b.reshape(-1, *[1] * len(s)) if b is not None else np.ascontiguousarray(out)


def instance_norm(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """torch's affine ``InstanceNormNd`` on one sample: x (C, *S) normalized per channel."""
    flat = x.reshape(x.shape[0], -1)
    mean = flat.mean(1, dtype=np.float64)
    var = np.square(flat - mean[:, None].astype(np.float32)).mean(1, dtype=np.float64)
    scale = weight / np.sqrt(var + eps)
    shift = bias - mean * scale
    flat = flat * scale[:, None].astype(np.float32) + shift[:, None].astype(np.float32)
    return flat.reshape(x.shape)


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


def _pool(x: np.ndarray, k: int, how) -> np.ndarray:
    """(C, H, W) -> (C, H // k, W // k) by ``how`` (np.max, np.mean) over k x k blocks."""
    c, h, w = x.shape
    return how(x[:, : h // k * k, : w // k * k].reshape(c, h // k, k, w // k, k), axis=(2, 4))


class _Weights:
    """A state dict taken key by key, strictly: a missing key, a shape that differs and a key
    left over are :class:`WeightsError` naming the file and the network."""

    def __init__(self, state: dict[str, np.ndarray], path: str, net: str):
        self.state, self.path, self.net, self.used = state, path, net, set()

    def get(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        if key not in self.state:
            raise self.error(f"missing key {key!r}")
        a = self.state[key]
        if a.shape != tuple(shape):
            raise self.error(f"{key} is {tuple(a.shape)} in the file, {tuple(shape)} in the network")
        self.used.add(key)
        return np.ascontiguousarray(a, np.float32)

    def conv(self, key: str, c_in: int, c_out: int, k: int, nd: int, stride: int = 1, pad: int = 0):
        w, b = self.get(f"{key}.weight", (c_out, c_in, *[k] * nd)), self.get(f"{key}.bias", (c_out,))
        return lambda x: conv(x, w, b, stride, pad)

    def conv_t(self, key: str, c_in: int, c_out: int, k: int, nd: int, stride: int, pad: int):
        w, b = self.get(f"{key}.weight", (c_in, c_out, *[k] * nd)), self.get(f"{key}.bias", (c_out,))
        return lambda x: conv_transpose(x, w, b, stride, pad)

    def norm(self, key: str, c: int):
        g, b = self.get(f"{key}.weight", (c,)), self.get(f"{key}.bias", (c,))
        return lambda x: instance_norm(x, g, b)

    def residual(self, key: str, c_in: int, c_out: int, nd: int = 2):
        """:class:`~hairsketch.models.blocks.Residual2d`: conv3-IN-ReLU-conv3-IN plus a skip."""
        c1, n1 = self.conv(f"{key}.body.0", c_in, c_out, 3, nd, pad=1), self.norm(f"{key}.body.1", c_out)
        c2, n2 = self.conv(f"{key}.body.3", c_out, c_out, 3, nd, pad=1), self.norm(f"{key}.body.4", c_out)
        skip = (lambda x: x) if c_in == c_out else self.conv(f"{key}.skip", c_in, c_out, 1, nd)
        return lambda x: skip(x) + n2(c2(_relu(n1(c1(x)))))

    def done(self) -> None:
        extra = sorted(set(self.state) - self.used)
        if extra:
            more = f" and {len(extra) - 3} more" if len(extra) > 3 else ""
            raise self.error(f"unexpected keys {', '.join(extra[:3])}{more}")

    def error(self, problem: str) -> WeightsError:
        return WeightsError(f"{self.path}: weights do not fit {self.net}: {problem}")


def _block(w: _Weights, key: str, layer, c: int):
    """``layer`` then InstanceNorm (``key``'s next index) then ReLU."""
    head, i = key.rsplit(".", 1)
    norm = w.norm(f"{head}.{int(i) + 1}", c)
    return lambda x: _relu(norm(layer(x)))


class NpS2O:
    """S2ONet's generator in numpy; ``self(x)``: x (in_channels, H, W) -> (out_channels, H, W)."""

    backend = "numpy"

    def __init__(self, config: S2OConfig, state: dict[str, np.ndarray], path: str = "<weights>"):
        self.config = cfg = config
        w, c = _Weights(state, path, "S2OGenerator"), cfg.in_channels
        self.down = []
        for i, out in enumerate(cfg.down_channels):
            self.down.append(_block(w, f"down.{3 * i}", w.conv(f"down.{3 * i}", c, out, 4, 2, 2, 1), out))
            c = out
        self.residual = [w.residual(f"residual.{i}", c, c) for i in range(cfg.n_residual)]
        self.up = []
        for i, out in enumerate(cfg.up_channels):
            self.up.append(_block(w, f"up.{3 * i}", w.conv_t(f"up.{3 * i}", c, out, 4, 2, 2, 1), out))
            c = out
        self.fine = None
        if cfg.residual:
            f = cfg.full_res_channels
            self.fine = (
                w.conv("fine.0", cfg.in_channels, f, 3, 2, pad=1),
                w.conv("fine.2", f, f, 3, 2, pad=1),
            )
            c += f
        self.head = w.conv("head", c, cfg.out_channels, 3, 2, pad=1)
        w.done()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        cfg = self.config
        factor = 2 ** len(cfg.down_channels)
        if x.ndim != 3 or x.shape[0] != cfg.in_channels or x.shape[1] % factor or x.shape[2] % factor:
            raise ValueError(f"NpS2O: expected ({cfg.in_channels}, H, W), H, W multiples of {factor}")
        with one_blas_thread():
            return self._forward(np.ascontiguousarray(x, np.float32))

    def _forward(self, x: np.ndarray) -> np.ndarray:
        cfg = self.config
        mask = x[cfg.mask_channel : cfg.mask_channel + 1]
        y = x
        for layer in (*self.down, *self.residual, *self.up):
            y = layer(y)
        if self.fine is None:
            return np.tanh(self.head(y)) * mask
        f = _relu(self.fine[1](_relu(self.fine[0](x))))
        out = x[3:5] + self.head(np.concatenate([y, f]))
        stroke = x[:2]
        on_stroke = np.abs(stroke).sum(0, keepdims=True) > 0
        return np.where(on_stroke, stroke, out) * mask


class NpO2V:
    """O2VNet's generator in numpy; ``self(x)``: x (3, S, S) -> field (3, D, H, W) in [-1, 1]."""

    backend = "numpy"

    def __init__(self, config: O2VConfig, state: dict[str, np.ndarray], path: str = "<weights>"):
        self.config = cfg = config
        w, c = _Weights(state, path, "O2VGenerator"), cfg.in_channels
        self.encoder = []
        for i, out in enumerate(cfg.encoder_channels):
            self.encoder.append(w.residual(f"encoder.{i}", c, out))
            c = out
        self.decoders = [self._decoder(w, f"decoders.{a}") for a in range(3)]
        if cfg.unet:
            (d1, d2), (u1, u2) = cfg.unet_down, cfg.unet_up
            self.down = [
                _block(w, f"down.{m}.0", w.conv(f"down.{m}.0", ci, co, 4, 3, 2, 1), co)
                for m, (ci, co) in enumerate(((3, d1), (d1, d2)))
            ]
            self.up = [
                _block(w, f"up.{m}.0", w.conv_t(f"up.{m}.0", ci, co, 4, 3, 2, 1), co)
                for m, (ci, co) in enumerate(((d2, u1), (u1 + d1, u2)))
            ]
            self.head = w.conv("head", u2 + 3, 3, 3, 3, pad=1)
            self.tile = []
            for m, (src, t) in enumerate(zip(O2V_TILE_SOURCE, (d1, d2, u1, u2), strict=True)):
                e = cfg.encoder_channels[src]
                self.tile.append((lambda x: x) if e == t else w.conv(f"tile.{m}", e, t, 1, 2))
        w.done()

    def _decoder(self, w: _Weights, key: str):
        cfg = self.config
        c = cfg.encoder_channels[-1]
        layers = [w.residual(f"{key}.0", c, c)]
        for j, s in enumerate(cfg.decoder_strides):
            i = 1 + 3 * j
            conv_t = w.conv_t(f"{key}.{i}", c, cfg.decoder_channels, 4 if s == 2 else 3, 2, s, 1)
            layers.append(_block(w, f"{key}.{i}", conv_t, cfg.decoder_channels))
            c = cfg.decoder_channels
        layers.append(w.conv(f"{key}.{1 + 3 * len(cfg.decoder_strides)}", c, cfg.depth, 1, 2))
        return layers

    def _tiled(self, m: int, feats2d: list[np.ndarray], vol: np.ndarray) -> np.ndarray:
        f = feats2d[O2V_TILE_SOURCE[m]]
        k = f.shape[-1] // vol.shape[-1]
        if k > 1:
            f = _pool(f, k, np.mean)
        return vol + self.tile[m](f)[:, None]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        cfg, s = self.config, self.config.image_size
        if x.shape != (cfg.in_channels, s, s):
            raise ValueError(f"NpO2V: expected ({cfg.in_channels}, {s}, {s}), got {x.shape}")
        with one_blas_thread():
            return self._forward(np.ascontiguousarray(x, np.float32))

    def _forward(self, x: np.ndarray) -> np.ndarray:
        cfg = self.config
        feats2d, y = [], x
        for block in self.encoder:
            y = block(y)
            feats2d.append(y)
            y = _pool(y, 2, np.max)
        vol = np.stack([_chain(dec, y) for dec in self.decoders])
        if not cfg.unet:
            return np.tanh(vol)
        e1 = self._tiled(0, feats2d, self.down[0](vol))
        e2 = self._tiled(1, feats2d, self.down[1](e1))
        u1 = self._tiled(2, feats2d, self.up[0](e2))
        u2 = self._tiled(3, feats2d, self.up[1](np.concatenate([u1, e1])))
        return np.tanh(self.head(np.concatenate([u2, vol])))


def _chain(layers, x: np.ndarray) -> np.ndarray:
    for layer in layers:
        x = layer(x)
    return x


def np_generator(network: str, preset: str, variant: str, state: dict[str, np.ndarray], path: str):
    """The numpy generator a weights sidecar names (network, preset, variant), with ``state``;
    as :func:`hairsketch.models.inference.load_generator` builds the torch one. ``occupancy``
    is the paper's threshold until the caller sets the calibrated one."""
    if network == "s2o":
        cfg = getattr(S2OConfig, preset)()
        net = NpS2O(cfg.with_residual() if variant == "residual" else cfg, state, path)
    elif network == "o2v":
        cfg = getattr(O2VConfig, preset)()
        net = NpO2V(replace(cfg, unet=False) if variant == "2d" else cfg, state, path)
    elif network == "v2v":
        from hairsketch.models.config import Delanoy2DConfig, V2VConfig
        from hairsketch.models.np_v2v import NpDelanoy2D, NpV2V

        if variant == "2d":
            net = NpDelanoy2D(getattr(Delanoy2DConfig, preset)(), state, path)
        else:
            net = NpV2V(getattr(V2VConfig, preset)(), state, path)
    else:
        raise WeightsError(f"{path}: the numpy backend has no network {network!r}; use torch")
    net.occupancy = OCCUPIED
    return net
