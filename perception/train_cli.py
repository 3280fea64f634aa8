"""Command-line pieces shared by the training commands (StereoPose and the baselines)."""
from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path

import torch

from perception.stereopose.evaluate_nocs import resolve_device

__all__ = ["add_common_arguments", "shortcut_overrides", "resolve_device", "total_steps", "command_line", "set_threads"]


def add_common_arguments(p: argparse.ArgumentParser, default_config: str = "cpu") -> None:
    """--config, --data, --val-data, --out, --steps/--epochs, --batch-size, --lr, --workers, --seed,
    --resume, --device, --threads, --set, --no-progress."""
    p.add_argument("--config", default=default_config, help="preset: cpu (default) or paper")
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
    p.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda, ...")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="config override, e.g. --set train.checkpoint_every=100 (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def shortcut_overrides(args: argparse.Namespace) -> list[str]:
    """--set items plus the --batch-size / --lr / --workers shortcuts."""
    overrides = list(args.set)
    for flag, key in ((args.batch_size, "train.batch_size"), (args.lr, "train.lr"), (args.workers, "train.workers")):
        if flag is not None:
            overrides.append(f"{key}={flag}")
    return overrides


def total_steps(args: argparse.Namespace, config_steps: int, samples: int, batch_size: int) -> int:
    """--steps, or --epochs x samples / batch size, or the config's step count (>= 1)."""
    if args.steps is not None:
        steps = args.steps
    elif args.epochs is not None:
        steps = math.ceil(args.epochs * samples / batch_size)
    else:
        steps = config_steps
    if steps < 1:
        raise ValueError(f"the number of training steps must be >= 1, got {steps}")
    return steps


def command_line(module: str, argv: list[str] | None) -> str:
    """The command as typed, for train.json."""
    return shlex.join(["python", "-m", module, *(sys.argv[1:] if argv is None else argv)])


def set_threads(threads: int | None) -> None:
    if threads:
        torch.set_num_threads(threads)
