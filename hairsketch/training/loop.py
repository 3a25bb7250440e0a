"""The training loop: WGAN-GP steps, validation, checkpoints, resume, curves, data parallel.

One loop serves every task (:mod:`.tasks`). Each step draws its batch
from ``(seed, rank, step)`` alone and reseeds torch the same way, so a run
resumed from a checkpoint continues exactly as the uninterrupted run would.

Data parallel: started by ``torchrun --nproc_per_node N``, every process
builds the same models (same seed), draws its own batch and, after each
backward, gradients are averaged over the processes with
``torch.distributed.all_reduce`` (gloo on CPU, NCCL on CUDA) before the
optimizer step: the same update DistributedDataParallel makes, done by
hand so that the gradient penalty's double backward never meets DDP's
reducer hooks. Rank 0 writes checkpoints and curves.

Files in ``out``: ``checkpoint.pt`` (models, optimizers, history; written
atomically every ``checkpoint_every`` steps and at the end),
``curves.png`` (the loss and validation curves) and ``history.json``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from hairsketch.dataset.build import DatasetError
from hairsketch.fileio import atomic_write
from hairsketch.progress import Progress
from hairsketch.training.data import DERIVED_KEYS, batch, load_split
from hairsketch.training.tasks import Task, make_task

__all__ = [
    "TrainConfig",
    "TrainError",
    "export_weights",
    "finish_distributed",
    "read_checkpoint",
    "train",
    "train_models",
]


class TrainError(ValueError):
    """A training run cannot start or resume (bad data, a checkpoint of another run)."""


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (saved in its checkpoint)."""

    network: str = "s2o"
    """"s2o" or "o2v"."""
    preset: str = "cpu"
    variant: str = "full"
    """Ablation: s2o "full" | "random"; o2v "full" | "no_proj" | "2d"."""
    steps: int = 2000
    batch_size: int = 8
    """Per process."""
    lr: float = 1e-4
    betas: tuple[float, float] = (0.5, 0.9)
    critic_steps: int = 1
    """Critic updates per generator update."""
    late_from: float = 0.5
    """Fraction of the steps after which the projection and Laplacian terms join (o2v)."""
    warmup: float = 0.0
    """Fraction of the steps trained on the L2 term alone, without the critic (see tasks)."""
    critic_warmup: int = 0
    """Steps right after the warm-up that train the critic alone, so that the
    generator first meets a critic that has learned something."""
    gan_lr: float = 1.0
    """The generator's learning rate after the warm-up, as a factor of ``lr``."""
    cosine: bool = False
    """Decay both learning rates along a half cosine, from ``lr`` at step 0 to 0 at the end."""
    adversarial: float = 1.0
    """Weight of the WGAN term in the generator loss (paper: 1)."""
    flip: bool = True
    """Mirror half of the samples left-right (the bust is symmetric)."""
    seed: int = 0
    log_every: int = 10
    val_every: int = 200
    val_samples: int = 64
    checkpoint_every: int = 100
    train_limit: int | None = None
    """Use only the first N training samples (tests)."""
    threads: int = 0
    """torch CPU threads (0: torch's default)."""
    device: str = "auto"
    weights: dict = field(default_factory=dict)
    """Loss-weight overrides passed to the task (alpha, beta, iota, ...)."""
    init_from: str | None = None
    """A weights file (``.pt``, :func:`export_weights`) of the same network, preset and
    variant that the generator starts from (fine-tuning on another dataset); the critic
    and the optimizers start fresh. Ignored when resuming or branching."""

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1 or self.critic_steps < 1:
            raise TrainError("steps, batch_size and critic_steps must be positive")
        if not (0.0 <= self.late_from <= 1.0 and 0.0 <= self.warmup <= 1.0):
            raise TrainError("late_from and warmup must be in [0, 1]")
        make_task(self.network, self.preset, self.variant)  # validates the names

    def task(self) -> Task:
        return make_task(
            self.network, self.preset, self.variant, adversarial=self.adversarial, **self.weights
        )


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise TrainError(f"device {name!r} requested but CUDA is not available")
    return torch.device(name)


def _distributed(device: torch.device) -> tuple[int, int]:
    """(rank, world size); initializes the process group under torchrun."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 0, 1
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return dist.get_rank(), dist.get_world_size()


def finish_distributed() -> None:
    """Tear down the process group :func:`train` started under torchrun (call once, at the end:
    gloo's threads abort the process if it exits with the group alive)."""
    if dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()


def _average_grads(model: torch.nn.Module, world: int) -> None:
    if world <= 1:
        return
    for p in model.parameters():
        if p.grad is not None:
            dist.all_reduce(p.grad, op=dist.ReduceOp.SUM)
            p.grad /= world


def _broadcast(model: torch.nn.Module, world: int) -> None:
    if world > 1:
        for t in model.state_dict().values():
            dist.broadcast(t, 0)


def read_checkpoint(path: str | os.PathLike) -> dict:
    """Load a checkpoint written by :func:`train` (tensors and plain data only)."""
    path = Path(path)
    if not path.is_file():
        raise TrainError(f"{path}: no checkpoint")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds on damaged files
        raise TrainError(f"{path}: not a readable checkpoint ({exc})") from exc


def _restore(ck: dict, gen, critic, opt_g, opt_c) -> tuple[dict, int]:
    gen.load_state_dict(ck["generator"])
    critic.load_state_dict(ck["critic"])
    opt_g.load_state_dict(ck["opt_g"])
    opt_c.load_state_dict(ck["opt_c"])
    return ck["history"], ck["step"]


def _branch(config: TrainConfig, path: str | os.PathLike, gen, critic, opt_g, opt_c) -> tuple[dict, int]:
    """Start a run from another run's checkpoint: its networks, optimizers, step and
    history (the paper's full objective shares its first half with the ablation
    trained without the projection terms). The branch's own best starts afresh."""
    ck = read_checkpoint(path)
    parent = ck.get("config") or {}
    for key in ("network", "preset", "batch_size", "seed"):
        if parent.get(key) != getattr(config, key):
            raise TrainError(
                f"{path}: cannot branch a run with {key} {getattr(config, key)!r} "
                f"from a checkpoint with {key} {parent.get(key)!r}"
            )
    if ck["step"] >= config.steps:
        raise TrainError(f"{path}: checkpoint is at step {ck['step']}, not before this run's {config.steps}")
    try:
        history, start = _restore(ck, gen, critic, opt_g, opt_c)
    except RuntimeError as e:
        raise TrainError(f"{path}: its networks do not fit variant {config.variant!r} ({e})") from None
    history = {k: v for k, v in history.items() if k != "best"}
    history["branched_from"] = {"checkpoint": str(path), "step": start, "config": parent}
    return history, start


def _init_generator(gen: torch.nn.Module, path: str) -> None:
    """Load a weights file (float16 state dict) into ``gen``, strictly, as float32."""
    from hairsketch.models.s2onet import WeightsError, load_weights

    try:
        load_weights(gen, path)
    except WeightsError as e:
        raise TrainError(f"--init: {e}") from None
    gen.float()


def _save_checkpoint(path: Path, state: dict) -> None:
    atomic_write(path, lambda f: torch.save(state, f))


def _validate(task: Task, gen, val: dict, device, bs: int) -> dict[str, float]:
    gen.eval()
    sums: dict[str, float] = {}
    n = len(val["style"])
    with torch.no_grad():
        for i in range(0, n, bs):
            idx = np.arange(i, min(i + bs, n))
            t = task.tensors(batch(val, idx, task.keys), device)
            m = task.metrics(task.predict(gen, t), t)
            for k, v in m.items():
                sums[k] = sums.get(k, 0.0) + v * len(idx)
    gen.train()
    return {k: v / n for k, v in sums.items()}


def plot_history(history: dict, path: str | os.PathLike, title: str) -> None:
    """Generator and critic losses, and the validation figures, side by side."""
    from hairsketch.core.plot import line_plot

    log = history["log"]
    steps = [r["step"] for r in log]
    panels = [
        (f"{title}: generator loss", {"loss G": (steps, [r["loss_g"] for r in log])}),
        (f"{title}: critic loss", {"loss D": (steps, [r["loss_c"] for r in log])}),
    ]
    val = history["val"]
    if val:
        vs = [r["step"] for r in val]
        for key in [k for k in val[0] if k != "step"]:
            panels.append((f"validation {key}", {key: (vs, [r[key] for r in val])}))
    line_plot(panels, path)


def train(
    config: TrainConfig,
    data: str | os.PathLike,
    out: str | os.PathLike,
    resume: bool = True,
    quiet: bool = False,
    stop_after: int | None = None,
    branch_from: str | os.PathLike | None = None,
) -> dict:
    """Train (or resume) a run; returns its history ``{"log": [...], "val": [...], "wall": s}``.

    ``stop_after`` ends this call after that many steps (the run stays resumable).
    ``branch_from``: a checkpoint of another run (same network, preset, batch
    size and seed) to start from when ``out`` has none of its own: the run
    goes on from that checkpoint's step with this config (``_branch``).
    """
    return train_models(config, data, out, resume, quiet, stop_after, branch_from)[0]


def train_models(
    config: TrainConfig,
    data: str | os.PathLike,
    out: str | os.PathLike,
    resume: bool = True,
    quiet: bool = False,
    stop_after: int | None = None,
    branch_from: str | os.PathLike | None = None,
) -> tuple[dict, torch.nn.Module, torch.nn.Module]:
    """:func:`train`, also returning this process's generator and critic."""
    out = Path(out)
    device = _device(config.device)
    rank, world = _distributed(device)
    if config.threads:
        torch.set_num_threads(config.threads)
    task = config.task()
    torch.manual_seed(config.seed)
    gen, critic = task.models()
    gen.to(device)
    critic.to(device)
    opt_g = torch.optim.Adam(gen.parameters(), lr=config.lr, betas=config.betas)
    opt_c = torch.optim.Adam(critic.parameters(), lr=config.lr, betas=config.betas)
    history: dict = {"log": [], "val": [], "wall": 0.0}
    start = 0
    ckpt_path = out / "checkpoint.pt"
    if resume and ckpt_path.exists():
        ck = read_checkpoint(ckpt_path)
        if _identity(ck.get("config")) != _identity(_plain(config)):
            raise TrainError(
                f"{ckpt_path}: checkpoint of a different run ({ck.get('config')}); "
                "use another --out or start fresh with --restart"
            )
        history, start = _restore(ck, gen, critic, opt_g, opt_c)
    elif branch_from is not None:
        history, start = _branch(config, branch_from, gen, critic, opt_g, opt_c)
    elif config.init_from is not None:
        _init_generator(gen, config.init_from)
        history["init_from"] = config.init_from
    _broadcast(gen, world)
    _broadcast(critic, world)

    stored = [k for k in task.keys if k not in DERIVED_KEYS]
    train_set = load_split(data, "train", stored, config.train_limit, quiet=quiet or rank > 0)
    train_set = task.prepare(train_set, data, "train")
    try:
        val_set = task.prepare(load_split(data, "val", stored, config.val_samples, quiet=True), data, "val")
    except DatasetError:
        val_set = None  # a dataset too small for a validation split
    n = len(train_set["style"])
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)

    def checkpoint(step: int) -> None:
        if rank:
            return
        state = {
            "config": _plain(config),
            "step": step,
            "generator": gen.state_dict(),
            "critic": critic.state_dict(),
            "opt_g": opt_g.state_dict(),
            "opt_c": opt_c.state_dict(),
            "history": history,
        }
        _save_checkpoint(ckpt_path, state)
        atomic_write(out / "history.json", lambda f: f.write(json.dumps(history, indent=1).encode()))
        plot_history(history, out / "curves.png", f"{config.network} {config.variant}")

    end = config.steps if stop_after is None else min(config.steps, start + stop_after)
    bar = Progress(
        config.steps,
        "steps",
        f"train {config.network}/{config.variant}",
        every=0.5,
        enabled=rank == 0 and not quiet,
    )
    bar.done = start
    t_start = time.perf_counter()
    wall0 = history["wall"]
    acc = {"loss_g": 0.0, "loss_c": 0.0, "n": 0}
    late_step = int(round(config.late_from * config.steps))
    warm_step = int(round(config.warmup * config.steps))
    with bar:
        for step in range(start, end):
            rng = np.random.default_rng([config.seed, rank, step])
            torch.manual_seed(int(rng.integers(2**62)))
            warm = step < warm_step
            critic_only = warm_step <= step < warm_step + config.critic_warmup
            decay = 0.5 * (1.0 + math.cos(math.pi * step / config.steps)) if config.cosine else 1.0
            for group in opt_g.param_groups:
                group["lr"] = config.lr * decay * (1.0 if warm else config.gan_lr)
            for group in opt_c.param_groups:
                group["lr"] = config.lr * decay
            lc = torch.zeros(())
            for _ in range(1 if warm else config.critic_steps):
                idx = rng.integers(0, n, config.batch_size)
                flips = rng.random(config.batch_size) < 0.5 if config.flip else None
                t = task.tensors(batch(train_set, idx, task.keys, flips), device)
                if warm:
                    break
                opt_c.zero_grad(set_to_none=True)
                lc = task.critic_loss(gen, critic, t)
                lc.backward()
                _average_grads(critic, world)
                opt_c.step()
            opt_g.zero_grad(set_to_none=True)
            late = step >= late_step
            if warm:
                lg, _ = task.warmup_loss(gen, t, late)
            else:
                lg, _ = task.generator_loss(gen, critic, t, late)
            if critic_only:
                lg = lg.detach()
            else:
                lg.backward()
                _average_grads(gen, world)
                opt_g.step()
            acc["loss_g"] += float(lg.detach())
            acc["loss_c"] += float(lc.detach())
            acc["n"] += 1
            done = step + 1
            if done % config.log_every == 0 or done == end:
                history["log"].append(
                    {"step": done, "loss_g": acc["loss_g"] / acc["n"], "loss_c": acc["loss_c"] / acc["n"]}
                )
                acc = {"loss_g": 0.0, "loss_c": 0.0, "n": 0}
            if val_set and rank == 0 and (done % config.val_every == 0 or done == config.steps):
                v = _validate(task, gen, val_set, device, config.batch_size)
                history["val"].append({"step": done, **v})
                best = history.get("best")
                if best is None or v[task.select] < best[task.select]:
                    history["best"] = {"step": done, **v}
                    atomic_write(out / "best.pt", lambda f: torch.save(gen.state_dict(), f))
            history["wall"] = wall0 + time.perf_counter() - t_start
            if done % config.checkpoint_every == 0 or done == end:
                checkpoint(done)
            if bar.enabled:
                last = history["log"][-1] if history["log"] else {"loss_g": float("nan"), "loss_c": 0.0}
                val = history["val"][-1] if history["val"] else {}
                note = f"G {last['loss_g']:.3g} D {last['loss_c']:.3g}" + "".join(
                    f" {k} {v:.3g}" for k, v in val.items() if k != "step"
                )
                bar.update(1, note=note)
    return history, gen, critic


#: Settings that do not change what a run computes: a run may resume with others.
_NOT_IDENTITY = ("threads", "device")


def _identity(config: dict | None) -> dict | None:
    return None if config is None else {k: v for k, v in config.items() if k not in _NOT_IDENTITY}


def _plain(config: TrainConfig) -> dict:
    """The config as plain data (lists, not tuples), as a checkpoint stores it."""
    return json.loads(json.dumps(asdict(config)))


def export_weights(
    checkpoint: str | os.PathLike,
    path: str | os.PathLike,
    metrics: dict | None = None,
    best: bool = False,
    data: str | os.PathLike | None = None,
) -> dict:
    """Write the generator of ``checkpoint`` as float16 weights plus a ``.json``
    sidecar (config, steps, wall time, ``metrics``); returns the sidecar. ``data``, the
    dataset trained on: its version and the range of its views go in the sidecar
    (``"data"``; :func:`hairsketch.models.inference.trained_views` reads them).

    With ``best``, the generator is the run's best on the validation split
    (``best.pt`` beside the checkpoint, chosen by the task's ``select`` figure).
    """
    ck = read_checkpoint(checkpoint)
    generator = ck["generator"]
    chosen = {"step": ck["step"]}
    if best:
        best_path = Path(checkpoint).with_name("best.pt")
        if "best" not in ck["history"] or not best_path.is_file():
            raise TrainError(f"{best_path}: the run has no validated best generator")
        generator = read_checkpoint(best_path)
        chosen = ck["history"]["best"]
    state = {k: (v.half() if v.is_floating_point() else v) for k, v in generator.items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: torch.save(state, f))
    meta = {
        "train_config": ck["config"],
        "steps": ck["step"],
        "chosen": chosen,
        "wall_s": round(ck["history"]["wall"], 1),
        "validation": ck["history"]["val"][-1] if ck["history"]["val"] else None,
        "metrics": metrics or {},
    }
    if data is not None:
        meta["data"] = _data_entry(data)
    atomic_write(path.with_suffix(".json"), lambda f: f.write(json.dumps(meta, indent=1).encode()))
    return meta


def _data_entry(data: str | os.PathLike) -> dict:
    """What a weights sidecar says of its training data: the dataset's version and the largest
    |yaw|, |pitch|, |roll| of its sample views (a v1 build's first view is the front)."""
    from hairsketch.dataset.build import load_manifest

    m = load_manifest(Path(data))
    sample = m.get("config", {}).get("sample", {})
    views = {k: float(sample[k]) for k in ("yaw", "pitch", "roll") if k in sample}
    return {"dataset_version": m.get("dataset_version", 1), "views": views}
