"""The command line every training command is built from (StereoPose and the baselines).

    COMMAND = TrainCommand(module="perception.baselines.spd.train", doc=__doc__, presets=get_spd_config,
                           samples=spd_samples, build=spd_training)
    main = COMMAND.main                      # main(argv=None) -> the train.json record

Every command takes --config, --data, --val-data, --out, --steps/--epochs, --batch-size, --lr,
--workers, --seed, --resume, --device, --threads, --set, --max-minutes, --no-progress, plus the
flags its `add_arguments` adds (turned into overrides by its `overrides`).
"""
from __future__ import annotations

import argparse
import math
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from perception.training.config import RunConfig, apply_overrides
from perception.training.device import resolve_device, set_threads
from perception.training.loop import ModelTraining, TrainRun, run_training


@dataclass(frozen=True)
class TrainCommand:
    """What makes one training command: its module, presets and model-specific parts."""

    module: str
    """`python -m` name, for --help and train.json."""
    doc: str
    """--help text (the command module's docstring)."""
    presets: Callable[[str], RunConfig]
    """--config name -> a fresh preset."""
    samples: Callable[[Path, RunConfig], int]
    """(training data directory, config) -> training samples (for --epochs)."""
    build: Callable[[TrainRun], ModelTraining]
    """The model's parts for the loop."""
    add_arguments: Callable[[argparse.ArgumentParser], None] | None = None
    """Adds the command's own flags."""
    overrides: Callable[[argparse.Namespace], list[str]] | None = None
    """The command's own flags as 'section.field=value' overrides."""
    summary_terms: tuple[str, ...] | None = None
    """Final loss terms printed at the end (None: all)."""

    def main(self, argv: list[str] | None = None) -> dict:
        """The command's entry point (see `train_main`)."""
        return train_main(self, argv)


def add_common_arguments(p: argparse.ArgumentParser, default_config: str = "cpu") -> None:
    """The flags every training command shares (see the module docstring)."""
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
    p.add_argument("--init", type=Path, default=None, metavar="CHECKPOINT",
                   help="warm start: initialise the weights that fit from this checkpoint directory")
    p.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda, ...")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="config override, e.g. --set train.checkpoint_every=100 (repeatable)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="wall-clock limit: stop (and checkpoint) after this many minutes (> 0)")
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


def build_parser(command: TrainCommand) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"python -m {command.module}", description=command.doc,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(p)
    if command.add_arguments is not None:
        command.add_arguments(p)
    return p


def build_config(command: TrainCommand, args: argparse.Namespace) -> RunConfig:
    """Preset + --set overrides + the shortcuts + the command's own flags."""
    extra = command.overrides(args) if command.overrides is not None else []
    return apply_overrides(command.presets(args.config), shortcut_overrides(args) + extra)


def train_main(command: TrainCommand, argv: list[str] | None = None) -> dict:
    """Parse `argv`, train, print a one-line summary; returns the train.json record."""
    parser = build_parser(command)
    args = parser.parse_args(argv)
    if args.max_minutes is not None and not args.max_minutes > 0:
        parser.error(f"--max-minutes must be > 0, got {args.max_minutes}")
    set_threads(args.threads)
    config = build_config(command, args)
    steps = total_steps(args, config.train.steps, command.samples(args.data, config), config.train.batch_size)
    run = TrainRun(config=config, data=args.data, out=args.out, steps=steps, seed=args.seed,
                   device=resolve_device(args.device), val_data=args.val_data, resume=args.resume,
                   progress=not args.no_progress, command=command_line(command.module, argv),
                   max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes, init=args.init)
    result = run_training(run, command.build)
    terms = command.summary_terms or tuple(result["final_losses"])
    losses = ", ".join(f"{k} {v:.4g}" for k, v in result["final_losses"].items() if k in terms)
    print(f"trained {result['steps']} steps ({result['epochs']:.2f} epochs) in {result['wall_time_s']:.0f} s "
          f"({result['step_time_s']:.2f} s/step) on {result['device']}; final: {losses}; checkpoint in {args.out}")
    return result
