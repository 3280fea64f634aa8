"""Train the SGPA-style RGB-D network on crop shards: SPD's samples (the exact `left_depth`,
corrupted by noise, holes and pushed-back blobs), SPD's training loop and command line.

    python -m perception.baselines.sgpa.train --config cpu --data data/stereopose_train \
        [--val-data data/stereopose_val] --out assets/checkpoints/sgpa [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

One network serves `sgpa_completed`, `sgpa_raw` and `sgpa_gtdepth` (they differ only in the depth
they are given). Writes OUT/{model.pt, config.json, train.json, loss_log.jsonl, loss_curve.png,
resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

from perception.baselines.sgpa.config import get_sgpa_config
from perception.baselines.sgpa.loss import SGPALoss
from perception.baselines.sgpa.model import SGPANet
from perception.baselines.spd.train import point_training
from perception.stereopose.shards import read_manifest
from perception.training.cli import TrainCommand
from perception.training.loop import ModelTraining, TrainRun

CURVE_TERMS = ("total", "corr", "chamfer", "entropy", "deform", "lowrank")


def sgpa_training(run: TrainRun) -> ModelTraining:
    """The SGPA network of `run.config` with its loss and SPD's crop-shard stream."""
    config = run.config
    return point_training(run, "SGPA", SGPANet(config.model), SGPALoss(config.loss, config.model.point_unit), CURVE_TERMS)


COMMAND = TrainCommand(module="perception.baselines.sgpa.train", doc=__doc__, presets=get_sgpa_config,
                       samples=lambda data, config: read_manifest(data).samples, build=sgpa_training)
main = COMMAND.main


if __name__ == "__main__":
    main()
