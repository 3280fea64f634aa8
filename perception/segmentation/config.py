"""Segmenter training configuration: dataclasses with a docstring per field, presets (the
inference settings, `SegmenterModelConfig` and `InstanceConfig`, are in `envs.segmenter.config`).

    cfg = get_segmenter_config("cpu")
    cfg = apply_overrides(cfg, ["model.width=24"])      # perception.training.config
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from envs.segmenter.config import SegmenterModelConfig
from perception.training.config import ImageDataConfig, RunConfig, TrainConfig, preset


@dataclass
class SegmenterLossConfig:
    """Cross-entropy on the class map plus a weighted binary term on the boundary map."""

    w_class: float = 1.0
    """Weight of the per-pixel class cross-entropy."""
    w_boundary: float = 1.0
    """Weight of the boundary binary cross-entropy."""
    boundary_pos_weight: float = 4.0
    """Positive-class weight of the boundary term (boundary pixels are rare)."""
    boundary_radius: int = 1
    """A target boundary pixel is an object pixel with another label (an object or background)
    within this many pixels (Chebyshev), at the network input resolution."""


@dataclass
class SegmenterDataConfig(ImageDataConfig):
    """Augmentation of the training views."""

    jitter: float = 0.2
    """Brightness/contrast/saturation jitter range for training (factor in [1 - j, 1 + j])."""
    flip: bool = True
    """Random horizontal flips for training."""
    train_crop: tuple[int, int] = (192, 144)
    """(W, H) random training crops of the views; (0, 0) = whole views (the network is fully
    convolutional and segments whole views at test time)."""
    object_crop_probability: float = 0.8
    """Chance that a training crop is centred on an object pixel (else anywhere)."""


SEGMENTER_TRAIN = partial(TrainConfig, batch_size=8, lr=2e-3, lr_milestones=(0.7, 0.9), lr_gamma=0.2, steps=3000,
                          grad_clip=5.0, checkpoint_every=200, val_every=200, val_batches=8, log_every=20, workers=0)
"""The segmenter's schedule defaults; keyword arguments override them."""


@dataclass
class SegmenterConfig(RunConfig, model=SegmenterModelConfig, loss=SegmenterLossConfig, data=SegmenterDataConfig,
                      train=SEGMENTER_TRAIN):
    """Everything that defines a segmenter and its training."""


def cpu_segmenter_config() -> SegmenterConfig:
    """For 2 CPU cores: about 0.4 M parameters at 320 x 240, batch 8 of 192 x 144 crops."""
    return SegmenterConfig(name="cpu")


SEGMENTER_PRESETS = {"cpu": cpu_segmenter_config}


def get_segmenter_config(name: str) -> SegmenterConfig:
    return preset(SEGMENTER_PRESETS, name, "segmenter config")
