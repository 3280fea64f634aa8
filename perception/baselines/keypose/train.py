"""Train the KeyPose-style stereo keypoint network on crop shards.

    python -m perception.baselines.keypose.train --config cpu --data data/stereopose_train \
        [--val-data data/stereopose_val] --out assets/checkpoints/keypose [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

The category mean keypoints and extents used by the pose fit are computed from the training
split's instances and stored as buffers in model.pt. Writes OUT/{model.pt, config.json,
train.json, loss_log.jsonl, loss_curve.png, resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import torch

from perception.baselines.keypose.keypoints import category_keypoint_table
from perception.baselines.keypose.config import KeyPoseConfig, get_keypose_config
from perception.baselines.keypose.data import keypose_stream
from perception.baselines.keypose.loss import KeyPoseLoss
from perception.baselines.keypose.model import KeyPoseNet
from perception.stereopose.shards import read_manifest
from perception.training.batches import LossFn
from perception.training.streams import stream_training
from perception.training.cli import TrainCommand
from perception.training.loop import ModelTraining, TrainRun

CURVE_TERMS = ("total", "uv", "disparity", "point_3d", "spread")


def keypose_model(config: KeyPoseConfig, split: str, instances: int | None) -> KeyPoseNet:
    """A fresh network with the category keypoint table of `split`'s first `instances` instances."""
    model = KeyPoseNet(config.model)
    canonical, extents = category_keypoint_table(split, instances)
    model.canonical.copy_(torch.from_numpy(canonical))
    model.mean_extents.copy_(torch.from_numpy(extents))
    return model


def keypose_loss_fn(loss: KeyPoseLoss) -> LossFn:
    """(model, batch) -> loss terms."""
    def compute(model: KeyPoseNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return loss(model(batch["stereo"], batch["category"]), batch)
    return compute


def keypose_training(run: TrainRun) -> ModelTraining:
    """The KeyPose network of `run.config` (keypoint table of the training split) with its loss and stream."""
    config = run.config
    manifest = read_manifest(run.data)
    instances = manifest.raw.get("generator", {}).get("instances")
    return stream_training(run, title="KeyPose", model=keypose_model(config, manifest.split, instances),
                           loss=keypose_loss_fn(KeyPoseLoss(config.loss, config.model.crop_size).to(run.device)),
                           open_stream=lambda root, **options: keypose_stream(root, config, **options)[0],
                           manifest_of=read_manifest, curve_terms=CURVE_TERMS,
                           info={"keypoint_table": {"split": manifest.split, "instances": instances}})


COMMAND = TrainCommand(module="perception.baselines.keypose.train", doc=__doc__, presets=get_keypose_config,
                       samples=lambda data, config: read_manifest(data).samples, build=keypose_training)
main = COMMAND.main


if __name__ == "__main__":
    main()
