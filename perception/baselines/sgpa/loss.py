"""SGPA's loss (docs/design.md §rivals): SPD's terms and weights (correspondence smooth-L1 1.0, chamfer
5.0, entropy 1e-4, deformation 0.01) plus the low-rank term 1.0: the chamfer distance between the
structure points and the observed points, in metres (the network sees points in units of
`model.point_unit`, so the squared distances are rescaled by point_unit^2).
"""
from __future__ import annotations

import torch

from perception.baselines.sgpa.config import SGPALossConfig
from perception.baselines.spd.loss import SPDLoss
from perception.stereopose.losses import chamfer_squared


class SGPALoss(SPDLoss):
    """forward(outputs, batch) -> {'total', 'corr', 'chamfer', 'entropy', 'deform', 'lowrank'} scalars.

    `batch` needs SPD's 'nocs' (B, n, 3) and 'model_points' (B, P, 3), and 'points' (B, n, 3) (the
    network's normalised input points) for the low-rank term, which is 0 without 'structure'.
    """

    def __init__(self, config: SGPALossConfig, point_unit: float):
        super().__init__(config)
        self.point_unit = float(point_unit)

    def forward(self, out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        terms = super().forward(out, batch)
        if "structure" in out:
            terms["lowrank"] = chamfer_squared(out["structure"], batch["points"]).mean() * self.point_unit ** 2
        else:
            terms["lowrank"] = torch.zeros((), device=terms["total"].device)
        terms["total"] = terms["total"] + self.config.w_lowrank * terms["lowrank"]
        return terms
