"""Train StereoPose on shards.

    python -m perception.train --config cpu --data DIR --out assets/checkpoints/stereopose_cpu
        [--val-data DIR] [--steps N | --epochs E] [--batch-size B] [--lr LR] [--seed S]
        [--resume] [--device auto|cpu|cuda] [--set section.field=value ...]
        [--no-back-view] [--no-parallax-attention] [--no-epipolar-loss]

The three --no-* flags are the paper's ablations A, B, C. --resume continues the optimiser,
schedule and step count from OUT/resume/state.pt (same options required); the data stream then
starts the next epoch's shuffled order. Writes OUT/{model.pt, config.json, train.json,
loss_log.jsonl, loss_curve.png, resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path

import torch

from perception.stereopose.config import StereoPoseConfig, apply_overrides, get_config
from perception.stereopose.evaluate_nocs import resolve_device
from perception.stereopose.shards import read_manifest
from perception.stereopose.trainer import TrainRun, train


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m perception.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="cpu", help="preset: cpu (default) or paper")
    p.add_argument("--data", required=True, type=Path, help="training shard directory (manifest.json)")
    p.add_argument("--val-data", type=Path, default=None, help="held-out shard directory for validation")
    p.add_argument("--out", required=True, type=Path, help="checkpoint directory to write")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--steps", type=int, default=None, help="optimisation steps (default: the config's)")
    length.add_argument("--epochs", type=float, default=None, help="passes over the training samples")
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--lr", type=float, default=None)
    p.add_argument("--workers", type=int, default=None, help="DataLoader workers (default: the config's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true", help="continue from OUT/resume/state.pt")
    p.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda, cuda:1, ...")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="config override, e.g. --set train.checkpoint_every=500 (repeatable)")
    p.add_argument("--no-back-view", action="store_true", help="ablation A: front-view NOCS only")
    p.add_argument("--no-parallax-attention", action="store_true", help="ablation B: no stereo fusion")
    p.add_argument("--no-epipolar-loss", action="store_true", help="ablation C: no epipolar loss")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def build_config(args: argparse.Namespace) -> StereoPoseConfig:
    """Preset + --set overrides + the CLI's shortcuts (batch size, lr, workers, ablations)."""
    overrides = list(args.set)
    if args.batch_size is not None:
        overrides.append(f"train.batch_size={args.batch_size}")
    if args.lr is not None:
        overrides.append(f"train.lr={args.lr}")
    if args.workers is not None:
        overrides.append(f"train.workers={args.workers}")
    for flag, key in ((args.no_back_view, "model.back_view"), (args.no_parallax_attention, "model.parallax_attention"),
                      (args.no_epipolar_loss, "loss.epipolar")):
        if flag:
            overrides.append(f"{key}=false")
    return apply_overrides(get_config(args.config), overrides)


def total_steps(args: argparse.Namespace, config: StereoPoseConfig) -> int:
    """--steps, or --epochs x samples / batch size, or the config's step count."""
    if args.steps is not None:
        steps = args.steps
    elif args.epochs is not None:
        steps = math.ceil(args.epochs * read_manifest(args.data).samples / config.train.batch_size)
    else:
        steps = config.train.steps
    if steps < 1:
        raise ValueError(f"the number of training steps must be >= 1, got {steps}")
    return steps


def main(argv: list[str] | None = None) -> dict:
    args = build_parser().parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    config = build_config(args)
    argv_used = sys.argv[1:] if argv is None else argv
    run = TrainRun(config=config, data=args.data, out=args.out, steps=total_steps(args, config), seed=args.seed,
                   device=resolve_device(args.device), val_data=args.val_data, resume=args.resume,
                   progress=not args.no_progress, command=shlex.join(["python", "-m", "perception.train", *argv_used]))
    result = train(run)
    losses = ", ".join(f"{k} {v:.4g}" for k, v in result["final_losses"].items()
                       if k in ("total", "nocs", "chamfer", "epipolar"))
    print(f"trained {result['steps']} steps ({result['epochs']:.2f} epochs) in {result['wall_time_s']:.0f} s "
          f"on {result['device']}; final: {losses}; checkpoint in {args.out}")
    return result


if __name__ == "__main__":
    main()
