"""Train DFNet depth completion on `depth-completion-shards-v1` frames.

    python -m perception.baselines.dfnet.train --config cpu --data data/depth_train \
        --val-data data/depth_test --out assets/checkpoints/dfnet [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

Writes OUT/{model.pt, config.json, train.json, loss_log.jsonl, loss_curve.png, resume/state.pt};
commit all but resume/.
"""
from __future__ import annotations

import torch

from perception.baselines.dfnet.dataset import depth_stream
from perception.baselines.dfnet.loss import DepthCompletionLoss
from perception.baselines.dfnet.shards import read_depth_manifest
from perception.baselines.dfnet.model import DFNet
from perception.baselines.dfnet.config import DFNetConfig, get_dfnet_config
from perception.training.batches import LossFn
from perception.training.streams import stream_training
from perception.training.cli import TrainCommand
from perception.training.loop import ModelTraining, TrainRun

CURVE_TERMS = ("total", "depth_mse", "normal", "object_rmse")


def dfnet_loss(config: DFNetConfig) -> LossFn:
    """(model, batch) -> loss terms; the batch holds rgb, raw, gt, objects, K (see depth_dataset)."""
    loss = DepthCompletionLoss(config.loss, config.model.depth_min, config.model.depth_max)

    def compute(model: DFNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return loss(model(batch["rgb"], batch["raw"]), batch["gt"], batch["objects"], batch["K"])
    return compute


def dfnet_training(run: TrainRun) -> ModelTraining:
    """DFNet of `run.config` with its loss and frame stream."""
    config = run.config
    return stream_training(run, title="DFNet", model=DFNet(config.model), loss=dfnet_loss(config),
                           open_stream=lambda root, **options: depth_stream(root, config.data, **options),
                           manifest_of=read_depth_manifest, curve_terms=CURVE_TERMS)


COMMAND = TrainCommand(module="perception.baselines.dfnet.train", doc=__doc__, presets=get_dfnet_config,
                       samples=lambda data, config: read_depth_manifest(data).samples, build=dfnet_training)
main = COMMAND.main


if __name__ == "__main__":
    main()
