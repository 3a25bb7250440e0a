"""``hairsketch train``: train a network, resumable."""

from __future__ import annotations

import os

from hairsketch.cli.registry import command


def _configure_train(p):
    p.add_argument("network", choices=["s2o", "o2v", "v2v"], help="which network")
    p.add_argument("--data", required=True, help="dataset folder (`data build`; for v2v, `data build-v2v`)")
    p.add_argument("--out", help="run folder for checkpoint.pt and curves.png (default runs/NETWORK-VARIANT)")
    p.add_argument("--preset", choices=["cpu", "paper", "tiny"], default="cpu", help="network sizes")
    p.add_argument(
        "--variant",
        default="full",
        help="ablation: s2o full|random (random-selection sketches)|residual (corrects the strokes' "
        "diffusion, copies the strokes); o2v full|no_proj|2d; "
        "v2v full|no_proj|2d (2d: the Delanoy-style 2D-only update)",
    )
    p.add_argument("--steps", type=int, default=2000, help="generator steps (default 2000)")
    p.add_argument("--batch", type=int, default=8, help="batch size per process (default 8)")
    p.add_argument("--lr", type=float, default=1e-4, help="Adam learning rate (default 1e-4)")
    p.add_argument(
        "--warmup",
        type=float,
        default=0.0,
        help="fraction of steps on the L2 term alone, no critic (default 0)",
    )
    p.add_argument(
        "--late-from",
        type=float,
        default=0.5,
        help="fraction of steps before the o2v projection/Laplacian terms",
    )
    p.add_argument("--critic-warmup", type=int, default=0, help="critic-only steps after the warm-up")
    p.add_argument("--gan-lr", type=float, default=1.0, help="generator lr factor after the warm-up")
    p.add_argument("--cosine", action="store_true", help="decay the learning rates along a half cosine")
    p.add_argument("--critic-steps", type=int, default=1, help="critic updates per generator update")
    p.add_argument("--adversarial", type=float, default=1.0, help="weight of the WGAN term (paper: 1)")
    p.add_argument(
        "--weight",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a loss weight (s2o: alpha, beta; o2v: iota, kappa, gamma, delta, epsilon; "
        "v2v: those and zeta, ori_mean)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--checkpoint-every", type=int, default=100, help="steps between checkpoints")
    p.add_argument("--val-every", type=int, default=200, help="steps between validations")
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (default: torch's)")
    p.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:N")
    p.add_argument("--restart", action="store_true", help="ignore an existing checkpoint in --out")
    p.add_argument(
        "--stop-after",
        type=int,
        help="end this call after N more steps, counted from the step it starts, resumes or branches at "
        "(the run stays resumable)",
    )
    p.add_argument(
        "--branch-from",
        metavar="CHECKPOINT.pt",
        help="start from another run's checkpoint (same network, preset, batch, seed), at its step",
    )
    p.add_argument(
        "--init",
        metavar="WEIGHTS.pt",
        help="start the generator from these weights (same network, preset, variant): fine-tune",
    )
    p.add_argument("--export", metavar="WEIGHTS.pt", help="at the end, write float16 generator weights here")
    p.add_argument("--best", action="store_true", help="export the best generator on the validation split")


def _weights(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--weight {item!r}: expected NAME=NUMBER") from None
    return out


@command(
    "train",
    "train S2ONet, O2VNet or V2VNet (resumable; data parallel under torchrun)",
    _configure_train,
)
def _train(args):
    from hairsketch.training.loop import TrainConfig, export_weights, finish_distributed, train

    config = TrainConfig(
        network=args.network,
        preset=args.preset,
        variant=args.variant,
        steps=args.steps,
        batch_size=args.batch,
        lr=args.lr,
        critic_steps=args.critic_steps,
        warmup=args.warmup,
        critic_warmup=args.critic_warmup,
        gan_lr=args.gan_lr,
        cosine=args.cosine,
        late_from=args.late_from,
        adversarial=args.adversarial,
        weights=_weights(args.weight),
        seed=args.seed,
        checkpoint_every=args.checkpoint_every,
        val_every=args.val_every,
        threads=args.threads,
        device=args.device,
        init_from=args.init,
    )
    out = args.out or os.path.join("runs", f"{args.network}-{args.variant}")
    try:
        history = train(
            config, args.data, out, not args.restart, stop_after=args.stop_after, branch_from=args.branch_from
        )
    finally:
        finish_distributed()
    if int(os.environ.get("RANK", "0")) == 0:
        last = history["val"][-1] if history["val"] else {}
        figures = ", ".join(f"{k} {v:.4g}" for k, v in last.items() if k != "step")
        done = history["log"][-1]["step"] if history["log"] else 0
        steps = f"{done} steps" + (f" of {config.steps}" if done < config.steps else "")
        print(f"{out}: {steps}, {history['wall']:.0f} s; validation {figures}")
        if args.export:
            export_weights(os.path.join(out, "checkpoint.pt"), args.export, best=args.best, data=args.data)
            print(f"wrote {args.export}")
            if args.network in ("o2v", "v2v"):
                from hairsketch.eval.models import calibrate_weights

                t = calibrate_weights(args.export, args.data)
                print(f"occupancy threshold calibrated on the val split: |v|^2 >= {t}")
