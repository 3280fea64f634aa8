"""The segmenter's inference settings: the network's shape and input resolution, and how its
per-pixel maps become instances and stereo slots (dataclasses with a docstring per field)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SegmenterModelConfig:
    """Shape of the encoder-decoder and the input resolution it runs at."""

    channels: tuple[int, ...] = (16, 32, 64, 96)
    """Channels at strides 2, 4, 8, 16 (encoder); the decoder mirrors them back to stride 2."""
    input_width: int = 320
    """Every view is resized (by area) to input_width x input_height before the network."""
    input_height: int = 240
    """See `input_width`."""
    classes: int = 4
    """Per-pixel classes: background, then the categories in `assets.CATEGORIES` order."""


@dataclass
class InstanceConfig:
    """How per-pixel maps become instances and how views are associated (no training involved)."""

    fg_threshold: float = 0.4
    """A pixel is glass when 1 − p(background) exceeds this (chosen on validation scenes,
    docs/decisions.md)."""
    boundary_threshold: float = 0.3
    """A glass pixel is a boundary pixel when p(boundary) exceeds this; cores are glass minus boundary."""
    min_core_px: int = 24
    """Cores smaller than this (input-resolution px) are dropped."""
    min_instance_px: int = 30
    """Instances smaller than this (input-resolution px) are dropped."""
    min_depth: float = 0.2
    """Nearest object depth (m) association allows: the largest disparity is fx * baseline / min_depth."""
    max_depth: float = 1.5
    """Farthest object depth (m): the smallest disparity is fx * baseline / max_depth."""
    min_pair_score: float = 0.2
    """Left-right pairs scoring below this stay unassociated."""


@dataclass(frozen=True)
class SegmenterInput:
    """What inference needs from a checkpoint's config.json: the network and its input normalisation."""

    model: SegmenterModelConfig
    rgb_mean: tuple[float, float, float]
    """Per-channel mean subtracted from RGB in [0, 1]."""
    rgb_std: tuple[float, float, float]
    """Per-channel std dividing RGB in [0, 1]."""
