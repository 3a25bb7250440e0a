"""Shipped networks for inference: find, load and run S2ONet, O2VNet and V2VNet.

Weights live in ``hairsketch/models/weights`` as ``NAME.pt`` (float16 state
dict, loaded with ``torch.load(weights_only=True)``) with a ``NAME.json``
sidecar written by :func:`hairsketch.training.loop.export_weights` that
names the network, preset and variant (and, since dataset v2, the views it
was trained on). The pipeline's networks are :data:`DEFAULTS`: since issue
18 the residual S2ONet ``s2o_v2`` and the O2VNet ``o2v_v2``, both trained on
dataset v2. The networks trained on dataset v1 stay for the comparison tables:
``s2o_v1`` (the paper's S2ONet; ``s2o.pt`` until then), ``s2o_random``, ``o2v_no_proj``, ``o2v_full``
and ``o2v_2d`` (docs/MODELS.md).

Backends: a network runs in torch or in numpy (:mod:`hairsketch.models.np_forward`,
:mod:`hairsketch.models.np_v2v`: the same weights read without torch, outputs within
1e-5 of torch's). :func:`load_generator` takes ``backend``, else the
process default (:func:`set_backend`; the environment variable
``HAIRSKETCH_BACKEND`` when set, else ``"torch"``): ``"torch"``, ``"numpy"``, or
``"auto"``, which is numpy unless torch is imported already (so a process that
never needs torch never pays its import). This module
imports torch only when a torch network is loaded or run.
"""

from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hairsketch.core.field import OCCUPIED
from hairsketch.models.config import O2VConfig, S2OConfig, WeightsError

if TYPE_CHECKING:
    from torch import nn

__all__ = [
    "BACKENDS",
    "WEIGHTS_DIR",
    "default_backend",
    "set_backend",
    "using_backend",
    "load_generator",
    "weights_info",
    "s2o_input",
    "sketch_to_orientation",
    "orientation_to_field",
    "raw_field",
    "is_update",
    "raw_update",
    "raw_update_field",
    "unit_field",
    "update_field",
    "trained_views",
    "view_note",
]

WEIGHTS_DIR = Path(__file__).with_name("weights")

#: What the pipeline runs when asked for "s2o" or "o2v": the trained variant with
#: the best validation figure (see docs/MODELS.md for the table and the choice).
DEFAULTS = {"s2o": "s2o_v2", "o2v": "o2v_v2", "v2v": "v2v"}

#: Where the networks run (module doc): ``auto`` is numpy unless torch is imported already.
BACKENDS = ("auto", "numpy", "torch")
_BACKEND_ENV = "HAIRSKETCH_BACKEND"
_backend: list[str] = []  # set_backend's choice, when made


def _known(name: str) -> str:
    """``name`` when it is one of :data:`BACKENDS`, else a ValueError naming them."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r} (known: {', '.join(BACKENDS)})")
    return name


def set_backend(name: str | None) -> None:
    """The process default backend of :func:`load_generator` (one of :data:`BACKENDS`; None:
    back to ``$HAIRSKETCH_BACKEND`` or torch)."""
    _backend[:] = [] if name is None else [_known(name)]


@contextmanager
def using_backend(name: str | None):
    """:func:`set_backend` for the ``with`` block only (None: leave the default as it is)."""
    before = list(_backend)
    if name is not None:
        set_backend(name)
    try:
        yield
    finally:
        _backend[:] = before


def default_backend() -> str:
    """The process default backend: :func:`set_backend`'s, else ``$HAIRSKETCH_BACKEND``, else torch."""
    name = _backend[0] if _backend else os.environ.get(_BACKEND_ENV, "").strip().lower() or "torch"
    if name not in BACKENDS:
        raise ValueError(f"{_BACKEND_ENV}={name!r} names no backend (known: {', '.join(BACKENDS)})")
    return name


def _path(name_or_path: str | os.PathLike) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".pt" or p.parent != Path("."):
        return p
    return WEIGHTS_DIR / f"{DEFAULTS.get(str(name_or_path), name_or_path)}.pt"


def weights_info(name_or_path: str | os.PathLike) -> dict:
    """The sidecar of a weights file (``NAME.json``)."""
    path = _path(name_or_path)
    side = path.with_suffix(".json")
    if not path.is_file():
        raise WeightsError(
            f"{path}: no weights file; train one with `hairsketch train ... --export {path}` "
            "(see docs/MODELS.md)"
        )
    try:
        if side.stat().st_size > 1 << 20:
            raise ValueError("over 1 MiB, not a sidecar")
        info = json.loads(side.read_text())
        cfg = info["train_config"]
        cfg["network"], cfg["preset"], cfg["variant"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
        raise WeightsError(
            f"{side}: missing or unreadable weights sidecar ({exc or type(exc).__name__})"
        ) from None
    for key, allowed in (("network", NETWORKS), ("preset", PRESETS), ("variant", None)):
        v = cfg[key]
        if not isinstance(v, str) or (allowed is not None and v not in allowed):
            known = f" (known: {', '.join(allowed)})" if allowed else ""
            raise WeightsError(f"{side}: train_config.{key} {v!r} names no {key}{known}")
    return info


#: What a sidecar may name: never an arbitrary attribute (``getattr`` on a config class).
NETWORKS = ("s2o", "o2v", "v2v")
PRESETS = ("cpu", "paper", "tiny")


def _build(network: str, preset: str, variant: str) -> nn.Module:
    from hairsketch.models.o2vnet import O2VGenerator
    from hairsketch.models.s2onet import S2OGenerator
    from hairsketch.models.v2vnet import Delanoy2DConfig, Delanoy2DGenerator, V2VConfig, V2VGenerator

    if preset not in PRESETS:
        raise WeightsError(f"unknown preset {preset!r} in weights sidecar (known: {', '.join(PRESETS)})")
    if network == "s2o":
        cfg = getattr(S2OConfig, preset)()
        return S2OGenerator(cfg.with_residual() if variant == "residual" else cfg)
    if network == "o2v":
        cfg = getattr(O2VConfig, preset)()
        return O2VGenerator(replace(cfg, unet=False) if variant == "2d" else cfg)
    if network == "v2v":
        if variant == "2d":
            return Delanoy2DGenerator(getattr(Delanoy2DConfig, preset)())
        return V2VGenerator(getattr(V2VConfig, preset)())
    raise WeightsError(f"unknown network {network!r} in weights sidecar")


#: The networks the numpy backend runs (:func:`hairsketch.models.np_forward.np_generator`).
NUMPY_NETWORKS = ("s2o", "o2v", "v2v")


@lru_cache(maxsize=8)
def _load(path: str, mtimes: tuple[float, float], backend: str):
    info = weights_info(path)
    cfg = info["train_config"]
    if backend == "numpy":
        from hairsketch.models.np_forward import np_generator
        from hairsketch.models.np_weights import read_state_dict

        model = np_generator(cfg["network"], cfg["preset"], cfg["variant"], read_state_dict(path), path)
    else:
        from hairsketch.models.s2onet import load_weights

        model = _build(cfg["network"], cfg["preset"], cfg["variant"])
        load_weights(model, path)
        model.eval()
    model.occupancy = float(info.get("calibration", {}).get("occupancy", OCCUPIED))
    return model


def load_generator(name_or_path: str | os.PathLike = "s2o", backend: str | None = None):
    """The generator of a weights file (a shipped name such as ``"s2o"``, or a path): a torch
    module in eval mode, or its numpy twin (``model.backend == "numpy"``), as ``backend``
    (one of :data:`BACKENDS`; None: the process default, :func:`default_backend`) says.

    Raises :class:`WeightsError` naming the file when it is missing or does not fit.
    """
    chosen = default_backend() if backend is None else _known(backend)
    path = _path(name_or_path)
    if not path.is_file():
        weights_info(path)  # raises the helpful error
    if chosen == "auto":  # resolved here, so that a model cached under one choice is never reused
        network = weights_info(path)["train_config"]["network"]
        chosen = "numpy" if "torch" not in sys.modules and network in NUMPY_NETWORKS else "torch"
    side = path.with_suffix(".json")
    # keyed on both files: a recalibrated sidecar gives a fresh model
    mtimes = (path.stat().st_mtime, side.stat().st_mtime if side.is_file() else 0.0)
    return _load(str(path), mtimes, chosen)


def _is_numpy(model) -> bool:
    return getattr(model, "backend", None) == "numpy"


def _run(model, *inputs: np.ndarray) -> np.ndarray:
    """The model on single samples (no batch axis), float32 in and out."""
    if _is_numpy(model):
        return model(*(np.ascontiguousarray(a, np.float32) for a in inputs))
    import torch

    with torch.inference_mode():
        x = [torch.from_numpy(np.ascontiguousarray(a, np.float32))[None] for a in inputs]
        return model(*x)[0].numpy()


def is_update(model) -> bool:
    """Whether ``model`` is an update network (V2VNet or the 2D-only update): its
    forward takes R(Y) (B, 3, D, H, W) and the maps, not the maps alone."""
    if _is_numpy(model):
        return bool(getattr(model, "update", False))
    from hairsketch.models.v2vnet import Delanoy2DGenerator, V2VGenerator

    return isinstance(model, (V2VGenerator, Delanoy2DGenerator))


def s2o_input(
    model: nn.Module, sketch_map: np.ndarray, mask: np.ndarray, diffusion: np.ndarray | None = None
) -> np.ndarray:
    """S2ONet's input (C, S, S) float32 for one sample: the sketch map (2, S, S), the mask (S, S)
    and, for the residual variant, the strokes' Laplacian diffusion over the mask (2, S, S;
    computed here when ``diffusion`` is None)."""
    m = np.asarray(mask, bool)
    parts = [sketch_map, m[None].astype(np.float32)]
    if model.config.residual:  # the residual variant corrects the strokes' diffusion
        if diffusion is None:
            from hairsketch.models.laplace import diffuse_strokes

            diffusion = diffuse_strokes(sketch_map, m)
        parts.append(diffusion)
    return np.concatenate(parts).astype(np.float32, copy=False)


def sketch_to_orientation(model: nn.Module, sketch_map: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """S2ONet: sketch map (2, S, S) + mask (S, S) -> dense orientation map (2, S, S), unit on the mask.

    The residual variant gets the strokes' Laplacian diffusion as its last two input channels."""
    s = model.config.image_size
    if sketch_map.shape != (2, s, s) or mask.shape != (s, s):
        raise ValueError(f"S2ONet needs a (2, {s}, {s}) sketch and a ({s}, {s}) mask")
    m = np.asarray(mask, bool)
    out = _run(model, s2o_input(model, sketch_map, m))
    length = np.sqrt((out**2).sum(0))
    good = m & (length > 1e-6)
    out[:, good] /= length[good]
    out[:, ~good] = 0.0
    return out


def orientation_to_field(model: nn.Module, orientation: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """O2VNet: orientation map (2, S, S) + normalized bust depth (S, S) -> field (3, D, H, W).

    Cells with ``|v|^2`` below the model's occupancy threshold (``model.occupancy``:
    calibrated on the validation split and stored in the weights sidecar; 0.5,
    the paper's, when absent) are set to zero; the others are normalized to
    unit vectors, so they count as occupied (the growth's convention).
    """
    return unit_field(model, raw_field(model, orientation, depth))


def raw_field(model: nn.Module, orientation: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """O2VNet's raw output (3, D, H, W) for an orientation map (2, S, S) and depth (S, S)."""
    s = model.config.image_size
    if orientation.shape != (2, s, s) or depth.shape != (s, s):
        raise ValueError(f"O2VNet needs a (2, {s}, {s}) orientation map and a ({s}, {s}) depth map")
    return _run(model, np.concatenate([orientation, depth[None]]))


def unit_field(model: nn.Module, field: np.ndarray) -> np.ndarray:
    """A raw network field (3, D, H, W) as the product uses it: cells with ``|v|^2`` at or
    above ``model.occupancy`` as unit vectors, the others zero."""
    length2 = (field**2).sum(0)
    occ = length2 >= getattr(model, "occupancy", OCCUPIED)
    return np.where(occ, field / np.sqrt(np.maximum(length2, 1e-12)), 0.0).astype(np.float32)


def raw_update(model: nn.Module, rotated: np.ndarray, maps: np.ndarray) -> np.ndarray:
    """V2VNet's raw output (3, D, H, W) for R(Y) (3, D, H, W) and maps (3, S, S)."""
    return _run(model, rotated, maps)


def raw_update_field(
    model: nn.Module, rotated: np.ndarray, orientation: np.ndarray, depth: np.ndarray
) -> np.ndarray:
    """V2VNet's raw output (3, D, H, W) for the rotated current field R(Y) (3, D, H, W), the new
    view's orientation map (2, S, S) and bust depth (S, S), their shapes checked."""
    cfg = model.config
    s, shape = cfg.image_size, cfg.field_shape
    if orientation.shape != (2, s, s) or depth.shape != (s, s) or rotated.shape != shape:
        raise ValueError(
            f"V2VNet needs a {shape} field, a (2, {s}, {s}) orientation map and a ({s}, {s}) depth map"
        )
    return raw_update(model, rotated, np.concatenate([orientation, depth[None]]))


def update_field(
    model: nn.Module, rotated: np.ndarray, orientation: np.ndarray, depth: np.ndarray
) -> np.ndarray:
    """V2VNet: :func:`raw_update_field`'s inputs -> the updated field Y* (3, D, H, W), thresholded
    and normalized as :func:`orientation_to_field` does."""
    return unit_field(model, raw_update_field(model, rotated, orientation, depth))


#: The views of dataset v1's samples, which weights without a ``"data"`` entry in their
#: sidecar were trained on: yaw within 30 degrees of the front, pitch and roll within 15.
V1_VIEWS = {"yaw": 30.0, "pitch": 15.0, "roll": 15.0}


def trained_views(name_or_path: str | os.PathLike) -> dict[str, float]:
    """The largest |yaw|, |pitch| and |roll| (degrees) of the views a weights file was
    trained on (its sidecar's ``data.views``, written by ``train --export``; else v1's)."""
    path = _path(name_or_path)
    side = path.with_suffix(".json")
    stamp = side.stat().st_mtime_ns if side.is_file() else 0
    return dict(_trained_views(str(path), stamp))


@lru_cache(maxsize=16)
def _trained_views(path: str, stamp: int) -> tuple[tuple[str, float], ...]:
    views = weights_info(path).get("data", {}).get("views") or V1_VIEWS
    return tuple((k, float(views.get(k, V1_VIEWS[k]))) for k in V1_VIEWS)


def view_note(view, names=("s2o", "o2v")) -> str | None:
    """One line when ``view`` (a :class:`~hairsketch.core.frame.View`) lies outside the views
    the networks ``names`` were trained on, else None; a missing weights file says nothing
    here (the build names it)."""
    angles = {"yaw": (view.yaw + 180.0) % 360.0 - 180.0, "pitch": view.pitch, "roll": view.roll}
    for name in names:
        try:
            limits = trained_views(name)
        except WeightsError:
            continue
        out = [k for k in limits if limits[k] < 180.0 and abs(angles[k]) > limits[k] + 1e-6]
        if out:
            have = ", ".join(f"{k} {angles[k]:.0f}°" for k in out)
            trained = ", ".join(f"{k} within ±{limits[k]:.0f}°" for k in out)
            return (
                f"this view ({have}) lies outside the views the shipped networks were trained on "
                f"({trained}); expect a poorer build"
            )
    return None
