"""KeyPose-style stereo keypoint estimator configuration: dataclasses with field docstrings, presets.

    cfg = get_keypose_config("cpu")       # or "paper"
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from perception.training.config import ImageDataConfig, RunConfig, TrainConfig, preset


@dataclass
class KeyPoseModelConfig:
    """A dilated CNN on the stacked left/right crops (KeyPose's early fusion)."""

    crop_size: int = 128
    """Side S of both crops (they share rows and scale)."""
    width: int = 64
    """Channels of the stride-4 trunk."""
    dilations: tuple[int, ...] = (1, 2, 4, 8, 16, 1, 2, 4, 8, 16)
    """One residual block (two 3x3 convs) per entry, with that dilation, at stride 4."""
    head_channels: int = 64
    """Channels of the 3x3 conv before the per-keypoint heatmap and disparity outputs."""


@dataclass
class KeyPoseLossConfig:
    """Per-keypoint (u, v, disparity) regression with symmetric orderings, plus 3D and spread terms."""

    w_uv: float = 1.0
    """L1 of the soft-argmax (u, v) in crop pixels / S."""
    w_disparity: float = 2.0
    """L1 of the crop disparity in crop pixels / S (depth hinges on it)."""
    w_3d: float = 0.5
    """L1 (m) of the triangulated keypoints."""
    w_spread: float = 0.01
    """Heatmap spread (expected squared distance from its mean, in (pixels / S)^2)."""
    min_disparity: float = 4.0
    """Full-image disparities are clamped to at least this (px) in the 3D term."""


@dataclass
class KeyPoseDataConfig(ImageDataConfig):
    """Normalisation and augmentation."""

    jitter: float = 0.2
    """Brightness/contrast/saturation jitter (shared by both views)."""


KEYPOSE_TRAIN = partial(TrainConfig, lr=1e-3, steps=30000)
"""KeyPose's schedule defaults; keyword arguments override them."""


@dataclass
class KeyPoseConfig(RunConfig, model=KeyPoseModelConfig, loss=KeyPoseLossConfig, data=KeyPoseDataConfig,
                    train=KEYPOSE_TRAIN):
    """Everything that defines a KeyPose-style model and its training: network shape (`model`),
    loss weights (`loss`), normalisation and augmentation (`data`), schedule (`train`)."""


def paper_keypose_config() -> KeyPoseConfig:
    """128 px crops, width 64, ten dilated residual blocks, batch 32 (for a GPU)."""
    return KeyPoseConfig(name="paper")


def cpu_keypose_config() -> KeyPoseConfig:
    """For 2 CPU cores: 128 px crops, width 48, eight dilated blocks, batch 16, 4000 steps (see
    `python -m studies.speed.baseline_step_time`)."""
    model = KeyPoseModelConfig(crop_size=128, width=48, dilations=(1, 2, 4, 8, 1, 2, 4, 8), head_channels=48)
    train = KEYPOSE_TRAIN(batch_size=16, steps=4000, checkpoint_every=500, val_every=500)
    return KeyPoseConfig(name="cpu", model=model, train=train)


KEYPOSE_PRESETS = {"paper": paper_keypose_config, "cpu": cpu_keypose_config}


def get_keypose_config(name: str) -> KeyPoseConfig:
    return preset(KEYPOSE_PRESETS, name, "KeyPose config")
