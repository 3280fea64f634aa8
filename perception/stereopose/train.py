"""Train StereoPose on shards.

    python -m perception.stereopose.train --config cpu --data DIR --out assets/checkpoints/stereopose_cpu
        [--val-data DIR] [--steps N | --epochs E] [--batch-size B] [--lr LR] [--seed S]
        [--resume] [--device auto|cpu|cuda] [--max-minutes M] [--set section.field=value ...]
        [--no-back-view] [--no-parallax-attention] [--no-epipolar-loss]

The three --no-* flags are the paper's ablations A, B, C. --resume continues the optimiser,
schedule and step count from OUT/resume/state.pt (same options required); the data stream then
starts the next epoch's shuffled order. --max-minutes ends the run (checkpointed, resumable) once
that much wall time has passed, even before the last step. Writes OUT/{model.pt, config.json, train.json,
loss_log.jsonl, loss_curve.png, resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from perception.stereopose.config import StereoPoseConfig, get_config
from perception.stereopose.shards import read_manifest
from perception.stereopose.training_task import stereopose_training
from perception.training import cli

ABLATIONS = (("no_back_view", "model.back_view"), ("no_parallax_attention", "model.parallax_attention"),
             ("no_epipolar_loss", "loss.epipolar"))


def _add_ablation_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-back-view", action="store_true", help="ablation A: front-view NOCS only")
    p.add_argument("--no-parallax-attention", action="store_true", help="ablation B: no stereo fusion")
    p.add_argument("--no-epipolar-loss", action="store_true", help="ablation C: no epipolar loss")


def _ablation_overrides(args: argparse.Namespace) -> list[str]:
    return [f"{key}=false" for flag, key in ABLATIONS if getattr(args, flag)]


COMMAND = cli.TrainCommand(module="perception.stereopose.train", doc=__doc__, presets=get_config,
                           samples=lambda data, config: read_manifest(Path(data)).samples, build=stereopose_training,
                           add_arguments=_add_ablation_flags, overrides=_ablation_overrides,
                           summary_terms=("total", "nocs", "chamfer", "epipolar"))


def build_parser() -> argparse.ArgumentParser:
    return cli.build_parser(COMMAND)


def build_config(args: argparse.Namespace) -> StereoPoseConfig:
    """Preset + --set overrides + the CLI's shortcuts (batch size, lr, workers, ablations)."""
    return cli.build_config(COMMAND, args)


main = COMMAND.main


if __name__ == "__main__":
    main()
