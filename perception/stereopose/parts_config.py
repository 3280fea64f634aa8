"""Config sections of the network parts StereoPose shares with the SPD baseline (docs/design.md §rivals):
the ResNet-18 + PSP colour backbone, the prior-deformation head and its loss weights. Each model's
config extends them with its own fields (`perception.stereopose.config`, `perception.baselines.spd.config`).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PSPBackboneConfig:
    """The dilated ResNet-18 + PSP module + decoder that gives per-pixel colour features (backbone.py)."""

    backbone_width: int = 64
    """Channels of the ResNet-18 stem and first stage; stages use w, 2w, 4w, 8w (paper 64)."""
    backbone_stride: int = 8
    """Output stride of the ResNet (8, 16 or 32); below 32 the last stages are dilated (PSPNet)."""
    psp_channels: int = 1024
    """Channels after the PSP bottleneck (SPD's PSPNet: 1024)."""
    decoder_channels: tuple[int, ...] = (256, 64)
    """Channels of the decoder stages; each is [x2 upsampling while the stride is above
    `feature_stride`], 3x3 conv, BN, ReLU. Needs >= log2(backbone_stride / feature_stride) stages."""
    feature_stride: int = 4
    """Stride of the per-pixel feature map (1/4 or 1/8 of the crop)."""
    feature_channels: int = 32
    """Channels C of the per-pixel features (SPD's PSPNet head: 32)."""


@dataclass
class PriorHeadConfig:
    """SPD's prior-deformation head: category prior encoder, assignment and deformation heads (head.py)."""

    n_prior_points: int = 1024
    """N: points of the category prior P (subsampled from 1024 by farthest-point sampling)."""
    local_dim: int = 64
    """Width of each instance local branch (two are concatenated; SPD 64)."""
    global_dim: int = 1024
    """Width of the instance and prior global features (SPD 1024)."""
    head_hidden: tuple[int, int] = (512, 256)
    """Hidden widths of the assignment and deformation heads (SPD 512, 256)."""
    deform_init_std: float = 1e-4
    """Std of the normal init of the last deformation layer (SPD: near zero)."""


@dataclass
class PriorLossConfig:
    """SPD's loss terms on the reconstruction P + D and the soft assignment."""

    w_chamfer: float = 5.0
    """Chamfer distance (squared, mean per direction, as SPD's code) between P + D and the model points."""
    w_entropy: float = 1e-4
    """Entropy of the soft assignments."""
    w_deform: float = 0.01
    """Mean deformation norm."""
