"""SGPA-style RGB-D estimator configuration (Chen & Dou, ICCV 2021): SPD's config plus the prior
adaptor, dataclasses with a docstring per field, presets.

    cfg = get_sgpa_config("cpu")      # or "paper" (SPD's dimensions + SGPA's 4-head, 64-wide adaptor)

SGPA trains on exactly SPD's samples (`spd_data`), so the data section and the schedule are
SPD's; the network is SPD's plus the adaptor, the loss SPD's plus the low-rank term.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from perception.baselines.spd.config import SPDConfig, SPDLossConfig, SPDModelConfig, cpu_spd_config
from perception.training.config import preset


@dataclass
class SGPAModelConfig(SPDModelConfig):
    """SPD's network shape plus the structure-guided prior adaptor (docs/design.md §rivals)."""

    attention_dim: int = 64
    """E: width of the adaptor's attention queries, keys and values (SGPA 64)."""
    attention_heads: int = 4
    """Attention heads of the adaptor (SGPA 4); must divide `attention_dim`."""
    adaptor_hidden: int = 128
    """Hidden width of the adaptor's residual MLP on the adapted prior features."""
    structure_points: int = 128
    """K: structure points the observed points are summarised into (softmax-weighted means over the
    n points) before the prior attends to them (SGPA 128); 0 = the prior attends to all n points."""


@dataclass
class SGPALossConfig(SPDLossConfig):
    """SPD's loss weights plus SGPA's low-rank term."""

    w_lowrank: float = 1.0
    """Chamfer distance (squared, metres) between the structure points and the observed points
    (SGPA's low-rank loss, weight 1.0); unused when `model.structure_points` is 0."""


@dataclass
class SGPAConfig(SPDConfig, model=SGPAModelConfig, loss=SGPALossConfig):
    """Everything that defines an SGPA-style model and its training: network shape (`model`: SPD's
    plus the prior adaptor), loss weights (`loss`: SPD's plus the low-rank term), sampling and
    augmentation (`data`: SPD's, the same sample stream), and the schedule (`train`: SPD's)."""


def paper_sgpa_config() -> SGPAConfig:
    """SPD's paper dimensions (n = N = 1024, 64/1024, heads 512-256) + SGPA's adaptor: 128
    structure points, 4 heads of width 64 in all (for a GPU)."""
    return SGPAConfig(name="paper")


def cpu_sgpa_config() -> SGPAConfig:
    """SPD's cpu preset (128 px crops, ResNet-18 at width 32, n = N = 256, global 512, heads
    256-128; batch 16, lr 1e-3, 3000 steps) + the adaptor with 64 structure points (n / 4)."""
    spd = cpu_spd_config()
    model = SGPAModelConfig(**dataclasses.asdict(spd.model), structure_points=64)
    return SGPAConfig(name="cpu", model=model, train=spd.train)


SGPA_PRESETS = {"paper": paper_sgpa_config, "cpu": cpu_sgpa_config}


def get_sgpa_config(name: str) -> SGPAConfig:
    return preset(SGPA_PRESETS, name, "SGPA config")
