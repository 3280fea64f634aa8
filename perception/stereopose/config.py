"""StereoPose configuration: dataclasses with one docstring per field, JSON round-trip, presets.

    cfg = get_config("cpu")                       # or "paper"
    cfg = apply_overrides(cfg, ["model.back_view=false", "train.lr=3e-4"])   # perception.training.config
    same = StereoPoseConfig.from_json(cfg.to_json())

The three ablation switches of the paper are `model.back_view` (A), `model.parallax_attention`
(B) and `loss.epipolar` (C).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from assets import CATEGORIES
from perception.stereopose.parts_config import PriorHeadConfig, PriorLossConfig, PSPBackboneConfig
from perception.training.config import ImageDataConfig, RunConfig, TrainConfig, apply_overrides, preset

__all__ = ["ModelConfig", "LossConfig", "DataConfig", "StereoPoseTrainConfig", "StereoPoseConfig", "PRESETS",
           "get_config", "apply_overrides", "validate_config", "check_categories"]


@dataclass
class ModelConfig(PSPBackboneConfig, PriorHeadConfig):
    """Network shape (backbone, parallax attention, prior-deformation head)."""

    crop_size: int = 224
    """Side S of the square input crops in pixels (the paper resizes crops to 224)."""
    psp_bins: tuple[int, ...] = (1, 2, 3, 6)
    """Pyramid pooling grid sizes of the PSP module."""
    parallax_attention: bool = True
    """Ablation B when False: no cross-view fusion; each view keeps its own features."""
    attention_channels: int = 32
    """Channels of the query/key 1x1 convolutions of the parallax attention."""
    attention_normalise: bool = True
    """Divide the row-whitened queries/keys by their per-row std (after the row-mean subtraction)."""
    valid_mask: str = "soft"
    """'soft' (iPASSR: tanh(5 * received mass)) or 'hard' (PASSRnet: received mass > threshold)."""
    valid_threshold: float = 0.1
    """Threshold on the received attention mass for the 'hard' valid mask."""
    n_sample_points: int = 1024
    """M: mask pixels sampled per view; NOCS is predicted for these."""
    pos_frequencies: int = 4
    """Fourier frequencies of the positional encoding of normalised crop coordinates."""
    back_view: bool = True
    """Ablation A when False: only front-view NOCS is predicted and supervised."""
    yaw_head: bool = False
    """Mugs get view-canonical NOCS (turned about y so +z faces the left camera, as bottles and
    cups) and a classifier over `yaw_bins` bins predicts that turn (perception.stereopose.yaw)."""
    yaw_bins: int = 36
    """Bins of the yaw classifier over [-pi, pi)."""


@dataclass
class LossConfig(PriorLossConfig):
    """Loss weights (paper: epipolar 0.01, chamfer 5.0, NOCS 1.0, entropy 1e-4, deform 0.01) and parameters."""

    epipolar: bool = True
    """Ablation C when False: no epipolar term."""
    w_epipolar: float = 0.01
    """lambda_1, epipolar residual (pixels)."""
    w_nocs: float = 1.0
    """lambda_3, NOCS L1 (front and back maps)."""
    epipolar_temperature: float = 1e-3
    """tau of the soft NOCS correspondence softmax(-||m_l - m_r||^2 / tau) (NOCS units^2)."""
    nocs_smooth_l1_beta: float = 0.0
    """0 = plain L1 (paper); > 0 = smooth L1 with this threshold (SPD used 0.1)."""
    w_yaw: float = 0.1
    """Weight of the yaw classifier's cross-entropy (mugs; only with model.yaw_head)."""
    yaw_sigma_bins: float = 1.0
    """Width of the von Mises soft yaw targets, in bins."""


@dataclass
class DataConfig(ImageDataConfig):
    """Loader settings: normalisation, augmentation, filtering, shuffling."""

    jitter_brightness: float = 0.2
    """Training colour jitter: brightness factor drawn from [1 - b, 1 + b] (same for both views)."""
    jitter_contrast: float = 0.2
    """Contrast factor range, as brightness."""
    jitter_saturation: float = 0.2
    """Saturation factor range, as brightness."""
    min_mask_pixels: int = 16
    """Samples whose left or right mask has fewer pixels are skipped (and counted)."""
    categories: tuple[str, ...] = ()
    """Train (and validate) on the samples of these categories only (names of `assets.CATEGORIES`,
    e.g. `data.categories=["mug"]`); empty: every sample of the shards."""


@dataclass
class StereoPoseTrainConfig(TrainConfig):
    """The shared schedule plus the warm-up of the epipolar term."""

    epipolar_start: float = 0.2
    """Fraction of the steps trained without the epipolar term (warm-up: the soft NOCS matches are
    meaningless, and their 1/tau-sharp gradients dominate, until the maps have formed)."""
    epipolar_ramp: float = 0.1
    """Fraction of the steps over which the epipolar weight then ramps linearly to full."""


STEREOPOSE_TRAIN = partial(StereoPoseTrainConfig, steps=60000, val_every=2000, val_batches=20)
"""StereoPose's schedule defaults (SPD's batch 32 and lr 1e-4); keyword arguments override them."""


@dataclass
class StereoPoseConfig(RunConfig, model=ModelConfig, loss=LossConfig, data=DataConfig,
                       train=STEREOPOSE_TRAIN):
    """Everything that defines a StereoPose model and its training: network shape and ablation
    switches A, B (`model`), loss weights and ablation switch C (`loss`), loader settings (`data`),
    optimisation schedule and epipolar warm-up (`train`)."""


def paper_config() -> StereoPoseConfig:
    """The published setting: 224 px crops, ResNet-18 width 64, M = N = 1024 (for a GPU)."""
    return StereoPoseConfig(name="paper")


def cpu_config() -> StereoPoseConfig:
    """The shipped default, sized to train on 2 CPU cores in about an hour.

    128 px crops, ResNet-18 at half width (32) with output stride 16 (layer 4 dilated) + PSP,
    features at stride 4 (32 x 32 rows for the parallax attention), M = N = 256, SPD head widths
    halved/quartered, and view-canonical mugs with the yaw classifier (`model.yaw_head`, docs/decisions.md;
    the paper preset keeps the published mug frame). Measured 1.72 s per batch of 16 (forward +
    backward + Adam, data loading included) on 2 threads, 2.42 s on 1 thread.
    """
    model = ModelConfig(crop_size=128, backbone_width=32, backbone_stride=16, psp_channels=256,
                        decoder_channels=(128, 64), feature_stride=4, feature_channels=32,
                        attention_channels=32, n_prior_points=256, n_sample_points=256,
                        local_dim=32, global_dim=256, head_hidden=(256, 128), yaw_head=True)
    train = STEREOPOSE_TRAIN(batch_size=16, lr=1e-3, steps=6000, checkpoint_every=500, val_every=500, val_batches=10)
    return StereoPoseConfig(name="cpu", model=model, train=train)


PRESETS = {"paper": paper_config, "cpu": cpu_config}


def get_config(name: str) -> StereoPoseConfig:
    """A fresh preset by name ('paper', 'cpu')."""
    return preset(PRESETS, name, "config")


def validate_config(config: StereoPoseConfig) -> None:
    """Raise ValueError when the model settings are inconsistent."""
    m = config.model
    if m.backbone_stride not in (8, 16, 32):
        raise ValueError(f"model.backbone_stride must be 8, 16 or 32, got {m.backbone_stride}")
    if m.feature_stride not in (1, 2, 4, 8, 16, 32) or m.feature_stride > m.backbone_stride:
        raise ValueError(f"model.feature_stride must be a power of two <= backbone_stride, got {m.feature_stride}")
    ups = (m.backbone_stride // m.feature_stride).bit_length() - 1
    if len(m.decoder_channels) < ups:
        raise ValueError(f"model.decoder_channels needs >= {ups} stages to go from stride "
                         f"{m.backbone_stride} to {m.feature_stride}, got {len(m.decoder_channels)}")
    if m.crop_size % m.backbone_stride:
        raise ValueError(f"model.crop_size {m.crop_size} must be a multiple of backbone_stride {m.backbone_stride}")
    if m.valid_mask not in ("soft", "hard"):
        raise ValueError(f"model.valid_mask must be 'soft' or 'hard', got {m.valid_mask!r}")
    if not 1 <= m.n_prior_points <= 1024:
        raise ValueError(f"model.n_prior_points must be in [1, 1024], got {m.n_prior_points}")
    if m.n_sample_points < 1:
        raise ValueError(f"model.n_sample_points must be >= 1, got {m.n_sample_points}")
    if m.yaw_head and m.yaw_bins < 4:
        raise ValueError(f"model.yaw_bins must be >= 4, got {m.yaw_bins}")
    if config.loss.epipolar_temperature <= 0:
        raise ValueError("loss.epipolar_temperature must be > 0")
    check_categories(config.data.categories)


def check_categories(categories: tuple[str, ...]) -> None:
    """ValueError unless `categories` (data.categories) are distinct names of `assets.CATEGORIES`."""
    unknown = [c for c in categories if c not in CATEGORIES]
    if unknown or len(set(categories)) != len(categories):
        raise ValueError(f"data.categories must be distinct names of {', '.join(CATEGORIES)}, got {list(categories)}")
