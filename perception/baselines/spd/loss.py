"""SPD's losses (docs/design.md §rivals): correspondence smooth-L1 (threshold 0.1) 1.0, assignment entropy
1e-4, chamfer on squared distances 5.0, mean deformation norm 0.01 — StereoPose's loss functions
with SPD's weights. Symmetric categories need no special case: the crop shards canonicalise
the yaw of bottles and cups, so their NOCS targets are consistent.
"""
from __future__ import annotations

import torch
from torch import nn

from perception.baselines.spd.config import SPDLossConfig
from perception.stereopose.losses import assignment_entropy, chamfer_squared, deformation_size, nocs_l1


class SPDLoss(nn.Module):
    """forward(outputs, batch) -> {'total', 'corr', 'chamfer', 'entropy', 'deform'} scalars.

    `batch` needs 'nocs' (B, n, 3) targets and 'model_points' (B, P, 3) NOCS surface points.
    """

    def __init__(self, config: SPDLossConfig):
        super().__init__()
        self.config = config

    def forward(self, out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        c = self.config
        terms = {"corr": nocs_l1(out["nocs"], batch["nocs"], c.corr_beta).mean(),
                 "chamfer": chamfer_squared(out["reconstruction"], batch["model_points"]).mean(),
                 "entropy": assignment_entropy(out["logits"]).mean(),
                 "deform": deformation_size(out["deformation"]).mean()}
        terms["total"] = (c.w_corr * terms["corr"] + c.w_chamfer * terms["chamfer"] + c.w_entropy * terms["entropy"]
                          + c.w_deform * terms["deform"])
        return terms
