"""DFNet (depth completion) configuration: dataclasses with a docstring per field, presets.

    cfg = get_dfnet_config("cpu")                 # or "paper"
    cfg = apply_overrides(cfg, ["train.lr=3e-4"])  # perception.training.config

Depth clip range [0.25, 1.3] m: our camera is 0.45–0.75 m from the table centre at 30–65°
elevation, and the glassware of 40 sampled scenes lay 0.28–0.88 m away (TransCG's [0.3, 1.0] m
would cut the nearest objects); the range keeps some table behind them, and farther table and
backdrop pixels are clipped to 1.3 m in input and target alike.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from perception.training.config import ImageDataConfig, RunConfig, TrainConfig, preset


@dataclass
class DFNetModelConfig:
    """Shape of the dense-block U-Net."""

    channels: tuple[int, ...] = (32, 64, 96, 128, 160)
    """Output channels of each scale's dense block, full resolution first; len - 1 = downsamplings."""
    growth: int = 16
    """Channels each dense layer adds (DenseNet's k)."""
    layers: int = 4
    """Dense layers per block."""
    stem_stride: int = 1
    """1: the first dense block runs at the input resolution (TransCG); 2: a strided stem halves
    it and a light full-resolution head (upsampled features + RGB + depth) restores it (CPU)."""
    depth_min: float = 0.25
    """Lower end of the depth clip range (m); see the module docstring."""
    depth_max: float = 1.3
    """Upper end of the depth clip range (m)."""


@dataclass
class DepthLossConfig:
    """Masked MSE plus a surface-normal term."""

    w_depth: float = 1.0
    """Weight of the masked MSE (metres^2) on pixels with a ground-truth depth."""
    w_normal: float = 0.01
    """Weight of the mean (1 - cos) between normals of the prediction and of the ground truth."""
    object_weight: float = 5.0
    """Per-pixel weight of object pixels (others weigh 1) in both terms."""


@dataclass
class DepthDataConfig(ImageDataConfig):
    """Input normalisation and augmentation."""

    jitter: float = 0.2
    """Brightness/contrast/saturation jitter range for training (factor in [1 - j, 1 + j])."""
    flip: bool = True
    """Random horizontal flips for training (intrinsics mirrored to match)."""
    train_crop: tuple[int, int] = (0, 0)
    """(W, H) random training crops of the frames (intrinsics shifted to match), centred on a
    random object pixel with probability `object_crop_probability`; (0, 0) = whole frames.
    The network is fully convolutional, so it still completes whole frames at test time."""
    object_crop_probability: float = 0.7
    """Chance that a training crop is centred on an object pixel (else anywhere)."""


DFNET_TRAIN = partial(TrainConfig, batch_size=8, lr=1e-3, lr_milestones=(0.5, 0.8), lr_gamma=0.2, steps=20000,
                      grad_clip=5.0, checkpoint_every=500, val_every=500, val_batches=8)
"""DFNet's schedule defaults (TransCG: lr 1e-3); keyword arguments override them."""


@dataclass
class DFNetConfig(RunConfig, model=DFNetModelConfig, loss=DepthLossConfig, data=DepthDataConfig,
                  train=DFNET_TRAIN):
    """Everything that defines a DFNet model and its training: network shape and depth range
    (`model`), loss weights (`loss`), loader settings (`data`), schedule (`train`)."""


def paper_dfnet_config() -> DFNetConfig:
    """TransCG-like: about 1 M parameters at 320 x 240, batch 16 (meant for a GPU)."""
    return DFNetConfig(name="paper", train=DFNET_TRAIN(batch_size=16))


def cpu_dfnet_config() -> DFNetConfig:
    """For 2 CPU cores: the same dense blocks (about 1 M parameters) behind a stride-2 stem
    (features at half resolution, a full-resolution head), trained on 160 x 128 crops of the
    320 x 240 frames, batch 8, 2000 steps (see `python -m studies.speed.baseline_step_time`)."""
    return DFNetConfig(name="cpu", model=DFNetModelConfig(stem_stride=2), data=DepthDataConfig(train_crop=(160, 128)),
                       train=DFNET_TRAIN(steps=2000, checkpoint_every=250, val_every=250, log_every=10))


DFNET_PRESETS = {"paper": paper_dfnet_config, "cpu": cpu_dfnet_config}


def get_dfnet_config(name: str) -> DFNetConfig:
    return preset(DFNET_PRESETS, name, "DFNet config")
