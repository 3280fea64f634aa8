"""Train the transparent-object segmenter on `segmentation-shards-v1` views.

    python -m perception.segmentation.train --config cpu --data TRAIN_SHARDS --val-data VAL_SHARDS \
        --out assets/checkpoints/segmenter [--steps N] [--threads 1] [--max-minutes M] [--set k=v ...]

Shards come from `python -m perception.segmentation.datagen`. Writes OUT/{model.pt, config.json,
train.json, render_settings.json, loss_log.jsonl, loss_curve.png, resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import torch

from envs.segmenter.model import SegmenterNet
from perception.segmentation.config import SegmenterConfig, get_segmenter_config
from perception.segmentation.data import segmentation_stream
from perception.segmentation.loss import segmenter_loss
from perception.segmentation.shards import read_segmentation_manifest
from perception.training.batches import LossFn
from perception.training.cli import TrainCommand
from perception.training.loop import ModelTraining, TrainRun
from perception.training.streams import stream_training

CURVE_TERMS = ("total", "classes", "boundary", "glass_iou")


def segmenter_training_loss(config: SegmenterConfig) -> LossFn:
    """(model, batch) -> loss terms (see perception.segmentation.loss)."""
    def compute(model: SegmenterNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return segmenter_loss(model(batch["rgb"]), batch, config.loss)
    return compute


def segmenter_training(run: TrainRun) -> ModelTraining:
    """SegmenterNet of `run.config` with its loss and view stream."""
    config = run.config
    radius = config.loss.boundary_radius
    return stream_training(run, title="Segmenter", model=SegmenterNet(config.model),
                           loss=segmenter_training_loss(config),
                           open_stream=lambda root, **options: segmentation_stream(root, config.data, radius, **options),
                           manifest_of=read_segmentation_manifest, curve_terms=CURVE_TERMS)


COMMAND = TrainCommand(module="perception.segmentation.train", doc=__doc__, presets=get_segmenter_config,
                       samples=lambda data, config: read_segmentation_manifest(data).samples, build=segmenter_training)
main = COMMAND.main


if __name__ == "__main__":
    main()
