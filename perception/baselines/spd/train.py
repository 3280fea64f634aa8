"""Train the SPD-style RGB-D network on crop shards, with the exact `left_depth` (corrupted by
noise, holes and pushed-back blobs) as its depth.

    python -m perception.baselines.spd.train --config cpu --data data/stereopose_train \
        [--val-data data/stereopose_val] --out assets/checkpoints/spd [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

One network serves `spd_completed`, `spd_raw` and `spd_gtdepth` (they differ only in the depth
they are given). Writes OUT/{model.pt, config.json, train.json, loss_log.jsonl, loss_curve.png,
resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import torch

from perception.baselines.spd.config import get_spd_config
from perception.baselines.spd.data import spd_stream
from perception.baselines.spd.loss import SPDLoss
from perception.baselines.spd.model import SPDNet
from perception.stereopose.shards import read_manifest
from perception.training.batches import LossFn
from perception.training.streams import stream_training
from perception.training.cli import TrainCommand
from perception.training.loop import ModelTraining, TrainRun

CURVE_TERMS = ("total", "corr", "chamfer", "entropy", "deform")


def spd_loss_fn(loss: SPDLoss) -> LossFn:
    """(model, batch) -> loss terms."""
    def compute(model: SPDNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return loss(model.forward_batch(batch), batch)
    return compute


def nocs_l1(model: SPDNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Validation figure: mean L1 norm of the NOCS error of the points."""
    return {"nocs_l1": (model.forward_batch(batch)["nocs"] - batch["nocs"]).abs().sum(-1).mean()}


def point_training(run: TrainRun, title: str, model: SPDNet, loss, curve_terms: tuple[str, ...]) -> ModelTraining:
    """A point-cloud network (SPD or SGPA) on SPD's crop-shard stream: exact `left_depth` with
    `corrupt_depth` augmentation, validated by the points' NOCS L1."""
    config = run.config
    return stream_training(run, title=title, model=model, loss=spd_loss_fn(loss),
                           open_stream=lambda root, **options: spd_stream(root, config, **options)[0],
                           manifest_of=read_manifest, curve_terms=curve_terms,
                           info={"depth": "left_depth (exact) with corrupt_depth augmentation"}, val_extra=nocs_l1)


def spd_training(run: TrainRun) -> ModelTraining:
    """The SPD network of `run.config` with its loss and crop-shard stream."""
    return point_training(run, "SPD", SPDNet(run.config.model), SPDLoss(run.config.loss), CURVE_TERMS)


COMMAND = TrainCommand(module="perception.baselines.spd.train", doc=__doc__, presets=get_spd_config,
                       samples=lambda data, config: read_manifest(data).samples, build=spd_training)
main = COMMAND.main


if __name__ == "__main__":
    main()
