"""What each network trains on: its models, its batch, its two losses and its figures.

A task turns a batch of dataset arrays (float32 numpy, see :mod:`.data`)
into tensors, and gives the critic loss, the generator loss and the
validation figures. The loop in :mod:`.loop` is the same for every task.

Inputs and targets (dataset keys, see ``hairsketch.dataset.samples``):

* ``s2o``: condition ``(sketch | sketch_random, mask)`` (B, 3, S, S) ->
  ``orientation`` (B, 2, S, S). Variant ``random`` trains on the
  random-selection sketches (the paper's ablation ii).
* ``o2v``: ``(orientation, depth)`` (B, 3, S, S) -> ``field`` (B, 3, D, H, W),
  with the projection and Laplacian terms switched on in the late phase of
  training (the paper trains the first half without them).

Warm-up (our addition, for a CPU budget): for the first steps of a run
the generator learns from the per-pixel L2 alone (plus, for O2VNet in the
late phase, the projection and Laplacian terms), with no critic; then the
paper's full WGAN-GP objective takes over. See docs/MODELS.md. Variants:
  ``no_proj`` never switches them on; ``2d`` is the Hair-GAN-style network
  without the 3D U-Net, trained the same way.

Data larger than the preset's sizes by an integer factor is subsampled
(nearest), so the tiny test presets train on any dataset.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from hairsketch.core.metrics import field_metrics, map_metrics
from hairsketch.models.losses import critic_loss, s2o_generator_loss
from hairsketch.models.o2v_losses import (
    laplacian_loss,
    o2v_critic_loss,
    o2v_generator_loss,
    proj_loss,
    visible_index,
)
from hairsketch.models.o2vnet import O2VConfig, O2VCritic, O2VGenerator
from hairsketch.models.s2onet import S2OConfig, S2OCritic, S2OGenerator
from hairsketch.models.v2v_losses import invisible_index, ori_loss, v2v_generator_loss
from hairsketch.models.v2vnet import Delanoy2DConfig, Delanoy2DGenerator, V2VConfig, V2VGenerator

__all__ = ["TASKS", "Task", "S2OTask", "O2VTask", "make_task", "PRESETS"]

PRESETS = ("paper", "cpu", "tiny")


def _fit(t: torch.Tensor, size: tuple[int, ...]) -> torch.Tensor:
    """Subsample the trailing dims of ``t`` to ``size`` (integer factors only)."""
    n = len(size)
    have = tuple(t.shape[-n:])
    if have == tuple(size):
        return t
    steps = []
    for a, b in zip(have, size, strict=True):
        if a % b:
            raise ValueError(f"data of size {have} does not subsample to the network's {tuple(size)}")
        steps.append(a // b)
    index = (Ellipsis, *(slice(s // 2, None, s) for s in steps))
    return t[index]


@dataclass
class Task:
    """Base: ``variant`` picks an ablation; ``preset`` the network sizes."""

    preset: str = "cpu"
    variant: str = "full"
    adversarial: float = 1.0
    """Weight of the WGAN term in the generator loss (the paper's is 1)."""

    name: ClassVar[str] = ""
    variants: ClassVar[tuple[str, ...]] = ("full",)
    select: ClassVar[str] = "mse"
    """The validation figure (lower is better) that picks a run's best generator."""

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; choose from {', '.join(PRESETS)}")
        if self.variant not in self.variants:
            raise ValueError(
                f"{self.name}: unknown variant {self.variant!r}; choose from {', '.join(self.variants)}"
            )

    @property
    def keys(self) -> tuple[str, ...]:
        raise NotImplementedError

    def models(self) -> tuple[nn.Module, nn.Module]:
        raise NotImplementedError

    def prepare(self, arrays: dict[str, np.ndarray], root, split: str) -> dict[str, np.ndarray]:
        """Arrays a task derives from a loaded split (none by default)."""
        return arrays

    def tensors(self, b: dict[str, np.ndarray], device) -> dict[str, torch.Tensor]:
        raise NotImplementedError

    def critic_loss(self, gen, critic, t) -> torch.Tensor:
        raise NotImplementedError

    def generator_loss(self, gen, critic, t, late: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """(loss, prediction)."""
        raise NotImplementedError

    def warmup_loss(self, gen, t, late: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """The warm-up phase's loss, no critic: the per-pixel (per-cell) L2,
        ``content(0)`` up to its factor, summed over the channels and averaged."""
        fake = gen(t["x"])
        return (fake - t["real"]).square().sum(1).mean(), fake

    def metrics(self, pred: torch.Tensor, t: dict[str, torch.Tensor]) -> dict[str, float]:
        raise NotImplementedError

    def predict(self, gen, t) -> torch.Tensor:
        return gen(t["x"])


@dataclass
class S2OTask(Task):
    name = "s2o"
    variants = ("full", "random", "residual")
    alpha: float = 0.01
    beta: float = 5.0

    def config(self) -> S2OConfig:
        cfg = getattr(S2OConfig, self.preset)()
        return cfg.with_residual() if self.variant == "residual" else cfg

    @property
    def keys(self):
        sketch = "sketch_random" if self.variant == "random" else "sketch"
        extra = ("diffusion",) if self.variant == "residual" else ()
        return (sketch, "sketch_mask", "mask", "orientation", *extra)

    def prepare(self, arrays: dict[str, np.ndarray], root, split: str) -> dict[str, np.ndarray]:
        """The residual variant's input: the strokes' diffusion over the drawn mask, per sample
        (computed once per dataset split and kept beside it, :func:`.data.diffusion_cache`)."""
        if self.variant != "residual":
            return arrays
        from hairsketch.training.data import diffusion_cache

        return {**arrays, "diffusion": diffusion_cache(arrays, root, split, self.keys[0], "sketch_mask")}

    def models(self):
        cfg = self.config()
        return S2OGenerator(cfg), S2OCritic(cfg)

    def tensors(self, b, device):
        """The input mask is the one the sketch was drawn with (v2's ``sketch_mask``; a v1
        sample's is its true mask); the loss and the figures count the pixels of both masks."""
        s = self.config().image_size
        sketch = torch.from_numpy(b[self.keys[0]])
        drawn = torch.from_numpy(b["sketch_mask"]).unsqueeze(1)
        parts = [sketch, drawn, *((torch.from_numpy(b["diffusion"]),) if "diffusion" in b else ())]
        x = _fit(torch.cat(parts, 1), (s, s)).to(device)
        true = _fit(torch.from_numpy(b["mask"]).unsqueeze(1), (s, s)).to(device)
        real = _fit(torch.from_numpy(b["orientation"]), (s, s)).to(device) * x[:, 2:3] * true
        return {"x": x, "real": real, "weight": x[:, 2] * true[:, 0]}

    def warmup_loss(self, gen, t, late):
        fake = gen(t["x"])
        return ((fake - t["real"]).square().sum(1) * t["weight"]).mean(), fake

    def critic_loss(self, gen, critic, t):
        with torch.no_grad():
            fake = gen(t["x"])
        return critic_loss(critic, t["real"], fake, t["x"])

    def generator_loss(self, gen, critic, t, late):
        fake = gen(t["x"])
        loss = s2o_generator_loss(
            lambda z, **kw: _scaled(critic, self.adversarial, z, **kw),
            fake,
            t["real"],
            t["x"],
            alpha=self.alpha,
            beta=self.beta,
        )
        return loss, fake

    def metrics(self, pred, t):
        mask = t["weight"] > 0.5
        return map_metrics(pred.detach().cpu().numpy(), t["real"].cpu().numpy(), mask.cpu().numpy())


def _scaled(critic, weight: float, x, return_features: bool = False):
    """The critic with its score scaled by ``weight`` (features unchanged)."""
    if not return_features:
        return critic(x) * weight
    score, feats = critic(x, return_features=True)
    return score * weight, feats


@dataclass
class O2VTask(Task):
    name = "o2v"
    variants = ("full", "no_proj", "2d")
    select = "angle"
    iota: float = 0.01
    kappa: float = 5.0
    gamma: float = 0.1
    delta: float = 0.5
    epsilon: float = 2e-5
    proj_normalized: float = 0.0
    """1: the projection terms compare directions (``proj_loss(normalized=True)``); 0: the raw form."""
    paper_sums: float = 0.0
    """1: in the warm-up, weigh the late terms against the per-cell L2 as the paper's
    unnormalized sums do (:func:`_projection_terms`); 0: gamma and delta times the
    per-pixel means and epsilon times the per-sample Laplacian sum."""

    def config(self) -> O2VConfig:
        cfg = getattr(O2VConfig, self.preset)()
        return replace(cfg, unet=False) if self.variant == "2d" else cfg

    @property
    def keys(self):
        return ("orientation", "depth", "sketch", "field")

    def models(self):
        cfg = self.config()
        return O2VGenerator(cfg), O2VCritic(cfg)

    def tensors(self, b, device):
        cfg = self.config()
        s = cfg.image_size
        ori = _fit(torch.from_numpy(b["orientation"]), (s, s))
        depth = _fit(torch.from_numpy(b["depth"]), (s, s)).unsqueeze(1)
        field = _fit(torch.from_numpy(b["field"]), (cfg.depth, cfg.volume_size, cfg.volume_size))
        t = {
            "x": torch.cat([ori, depth], 1).to(device),
            "real": field.to(device),
            "orientation": ori.to(device),
            "sketch": _fit(torch.from_numpy(b["sketch"]), (s, s)).to(device),
        }
        t["index"], t["valid"] = visible_index(t["real"])
        return t

    def critic_loss(self, gen, critic, t):
        with torch.no_grad():
            fake = gen(t["x"])
        return o2v_critic_loss(critic, t["real"], fake)

    def _o2v_terms(self, t: dict[str, torch.Tensor]) -> dict:
        """The keyword arguments of :func:`o2v_generator_loss` besides the tensors and the phase."""
        return {
            "index": t["index"],
            "valid": t["valid"],
            "iota": self.iota,
            "kappa": self.kappa,
            "gamma": self.gamma,
            "delta": self.delta,
            "epsilon": self.epsilon,
            "proj_normalized": bool(self.proj_normalized),
        }

    def generator_loss(self, gen, critic, t, late):
        fake = gen(t["x"])
        loss = o2v_generator_loss(
            lambda z, **kw: _scaled(critic, self.adversarial, z, **kw),
            fake,
            t["real"],
            t["orientation"],
            t["sketch"],
            with_projection=late and self.variant != "no_proj",
            **self._o2v_terms(t),
        )
        return loss, fake

    def warmup_loss(self, gen, t, late):
        loss, fake = super().warmup_loss(gen, t, late)
        if late and self.variant != "no_proj":
            loss = loss + _projection_terms(self, fake, t)
        return loss, fake

    def metrics(self, pred, t):
        return field_metrics(pred.detach().cpu().numpy(), t["real"].cpu().numpy())


#: The paper's iota and its cell count (96 x 128 x 128): the scale of its summed content(0).
PAPER_IOTA = 0.01
PAPER_CELLS = 96 * 128 * 128


def _projection_terms(task, fake: torch.Tensor, t: dict[str, torch.Tensor]) -> torch.Tensor:
    """gamma L_proj1 + delta L_proj2 + epsilon L_lap, as the warm-up adds them in the late phase.

    With ``task.paper_sums`` the terms are the paper's per-sample sums (the
    projections over the 128 px pixels) divided by ``PAPER_IOTA * PAPER_CELLS``,
    the factor between the paper's summed ``iota content(0)`` and the warm-up's
    per-cell mean L2; the Laplacian is its per-cell mean, as a sum over the
    paper's cells would be. So a visible pixel's L_proj1 weighs gamma / iota =
    10 cells of L2, a stroke pixel's L_proj2 50, and the Laplacian 0.002 of a
    cell's, at either preset (a half-resolution cell stands for 8 of the paper's).
    """
    norm = bool(task.proj_normalized)
    ori_region = t["orientation"].abs().sum(1) > 0
    sketch_region = t["sketch"].abs().sum(1) > 0
    if task.paper_sums:
        red, scale = "sum", 1.0 / (PAPER_IOTA * PAPER_CELLS)
        lap = laplacian_loss(fake, t["real"], "mean") * fake.shape[1] * PAPER_CELLS
    else:
        red, scale, lap = "mean", 1.0, laplacian_loss(fake, t["real"])
    return scale * (
        task.gamma * proj_loss(fake, t["index"], t["valid"], t["orientation"], ori_region, red, norm)
        + task.delta * proj_loss(fake, t["index"], t["valid"], t["sketch"], sketch_region, red, norm)
        + task.epsilon * lap
    )


@dataclass
class V2VTask(O2VTask):
    """``v2v``: ``(rotated, (orientation, depth))`` -> ``field``: R(Y) and the new
    view's maps in, the new view's true field out, plus zeta L_ori keeping the
    voxels hidden in the new view equal to R(Y). Variants: ``full``; ``no_proj``
    (never the projection and Laplacian terms); ``2d``, the Delanoy-style
    2D-only update network, trained the same way as ``no_proj``.

    ``ori_mean`` 1 (default) averages L_ori over the hidden voxels, so that
    zeta = 0.1 weighs a hidden voxel's R(Y) term against the per-cell L2 of the
    warm-up; 0 is the paper's per-sample sum (docs/MODELS.md)."""

    name = "v2v"
    variants = ("full", "no_proj", "2d")
    zeta: float = 0.1
    ori_mean: float = 1.0

    def config(self):
        cls = Delanoy2DConfig if self.variant == "2d" else V2VConfig
        return getattr(cls, self.preset)()

    @property
    def keys(self):
        return ("rotated", "orientation", "depth", "sketch", "field")

    def models(self):
        cfg = self.config()
        gen = Delanoy2DGenerator(cfg) if self.variant == "2d" else V2VGenerator(cfg)
        return gen, O2VCritic(cfg.critic_config())

    def tensors(self, b, device):
        t = super().tensors(b, device)
        cfg = self.config()
        rotated = _fit(torch.from_numpy(b["rotated"]), (cfg.depth, cfg.volume_size, cfg.volume_size))
        t["rotated"] = rotated.to(device)
        t["invisible"] = invisible_index(t["rotated"])
        return t

    @property
    def _reduction(self) -> str:
        return "mean" if self.ori_mean else "sum"

    def predict(self, gen, t):
        return gen(t["rotated"], t["x"])

    def critic_loss(self, gen, critic, t):
        with torch.no_grad():
            fake = self.predict(gen, t)
        return o2v_critic_loss(critic, t["real"], fake)

    def generator_loss(self, gen, critic, t, late):
        fake = self.predict(gen, t)
        loss = v2v_generator_loss(
            lambda z, **kw: _scaled(critic, self.adversarial, z, **kw),
            fake,
            t["real"],
            t["rotated"],
            t["orientation"],
            t["sketch"],
            invisible=t["invisible"],
            with_projection=late and self.variant == "full",
            zeta=self.zeta,
            ori_reduction=self._reduction,
            **self._o2v_terms(t),
        )
        return loss, fake

    def warmup_loss(self, gen, t, late):
        fake = self.predict(gen, t)
        loss = (fake - t["real"]).square().sum(1).mean()
        loss = loss + self.zeta * ori_loss(fake, t["rotated"], t["invisible"], self._reduction)
        if late and self.variant == "full":
            loss = loss + _projection_terms(self, fake, t)
        return loss, fake

    def metrics(self, pred, t):
        m = super().metrics(pred, t)
        hidden = t["invisible"].unsqueeze(1)
        err = ((pred.detach() - t["rotated"]).square() * hidden).sum()
        m["keep"] = float(err / hidden.sum().clamp(min=1))
        return m


TASKS: dict[str, type[Task]] = {"s2o": S2OTask, "o2v": O2VTask, "v2v": V2VTask}


def make_task(name: str, preset: str = "cpu", variant: str = "full", **weights) -> Task:
    """The task ``name`` ("s2o", "o2v" or "v2v")."""
    if name not in TASKS:
        raise ValueError(f"unknown network {name!r}; choose from {', '.join(TASKS)}")
    cls = TASKS[name]
    known = {f.name for f in fields(cls)} - {"preset", "variant"}
    unknown = sorted(set(weights) - known)
    if unknown:
        raise ValueError(
            f"{name}: unknown loss weight {', '.join(unknown)}; known: {', '.join(sorted(known))}"
        )
    return cls(preset=preset, variant=variant, **weights)
