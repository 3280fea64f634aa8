"""SPD-style RGB-D estimator configuration: dataclasses with a docstring per field, presets.

    cfg = get_spd_config("cpu")       # or "paper" (docs/design.md §rivals: n = N = 1024, 64/1024/512-256)
"""
from __future__ import annotations

from dataclasses import dataclass

from perception.stereopose.parts_config import PriorHeadConfig, PriorLossConfig, PSPBackboneConfig
from perception.training.config import ImageDataConfig, RunConfig, TrainConfig, preset


@dataclass
class SPDModelConfig(PSPBackboneConfig, PriorHeadConfig):
    """Network shape (docs/design.md §rivals)."""

    crop_size: int = 128
    """Side S of the RGB crop fed to the backbone (SPD: 192; our crop shards store 128)."""
    n_points: int = 1024
    """n: object points sampled from the depth inside the mask."""
    point_unit: float = 0.1
    """Points enter the network as (p - median(p)) / point_unit (metres)."""


@dataclass
class SPDLossConfig(PriorLossConfig):
    """Loss weights (docs/design.md §rivals)."""

    w_corr: float = 1.0
    """Correspondence smooth-L1 between predicted and true NOCS of the points."""
    corr_beta: float = 0.1
    """Smooth-L1 threshold (NOCS units)."""


@dataclass
class SPDDataConfig(ImageDataConfig):
    """Sampling and augmentation of training samples from the crop shards' `left_depth`."""

    jitter: float = 0.2
    """Brightness/contrast/saturation jitter range (training)."""
    min_points: int = 32
    """Samples (and, at test time, objects) with fewer valid depth pixels in the mask are skipped."""
    augment_probability: float = 0.8
    """Chance that a training sample's depth is corrupted (else it stays exact)."""
    noise_std: float = 0.004
    """Largest per-pixel Gaussian depth noise std (m); each sample draws its std in [0, this]."""
    hole_fraction: float = 0.5
    """Largest fraction of the mask's depth removed in random elliptical holes."""
    outlier_fraction: float = 0.3
    """Largest fraction of the mask's pixels pushed back (the sensor seeing through the glass)."""
    outlier_shift: tuple[float, float] = (0.01, 0.15)
    """Range of the push-back (m) of outlier pixels, drawn per blob."""


@dataclass
class SPDConfig(RunConfig, model=SPDModelConfig, loss=SPDLossConfig, data=SPDDataConfig):
    """Everything that defines an SPD-style model and its training: network shape (`model`), loss
    weights (`loss`), sampling and augmentation (`data`); the shared schedule defaults (`train`)
    are SPD's: batch 32, lr 1e-4, 40k steps."""


def paper_spd_config() -> SPDConfig:
    """SPD's dimensions: n = N = 1024, ResNet-18 (64) + PSP, 64/1024, heads 512-256 (for a GPU)."""
    return SPDConfig(name="paper")


def cpu_spd_config() -> SPDConfig:
    """For 2 CPU cores: 128 px crops, ResNet-18 at width 32, stride 16, PSP 256; n = N = 256;
    global 512, heads 256-128; batch 16, lr 1e-3, 3000 steps (see
    `python -m studies.speed.baseline_step_time`)."""
    model = SPDModelConfig(crop_size=128, backbone_width=32, backbone_stride=16, psp_channels=256,
                           decoder_channels=(128, 64), n_points=256, n_prior_points=256, global_dim=512,
                           head_hidden=(256, 128))
    train = TrainConfig(batch_size=16, lr=1e-3, steps=3000, checkpoint_every=500, val_every=500)
    return SPDConfig(name="cpu", model=model, train=train)


SPD_PRESETS = {"paper": paper_spd_config, "cpu": cpu_spd_config}


def get_spd_config(name: str) -> SPDConfig:
    return preset(SPD_PRESETS, name, "SPD config")
