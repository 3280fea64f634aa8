"""DFNet's loss: masked MSE on pixels with a ground-truth depth, weighted up on object pixels,
plus a surface-normal term (normals from depth gradients of the back-projected points).

Tensors: depths (B, 1, H, W) metres (gt 0 = no value), object mask (B, H, W) bool/float,
K (B, 3, 3) at the image's resolution.
"""
from __future__ import annotations

import torch
from torch import nn

from perception.baselines.dfnet.config import DepthLossConfig


def backproject(depth: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) z-depth -> (B, 3, H, W) camera points (pixel centres at integers)."""
    b, _, h, w = depth.shape
    v, u = torch.meshgrid(torch.arange(h, device=depth.device, dtype=depth.dtype),
                          torch.arange(w, device=depth.device, dtype=depth.dtype), indexing="ij")
    fx, fy = K[:, 0, 0].view(b, 1, 1, 1), K[:, 1, 1].view(b, 1, 1, 1)
    cx, cy = K[:, 0, 2].view(b, 1, 1, 1), K[:, 1, 2].view(b, 1, 1, 1)
    z = depth
    return torch.cat([(u - cx) / fx * z, (v - cy) / fy * z, z], dim=1)


def surface_normals(depth: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """(B, 3, H-1, W-1) unit normals from forward differences of the back-projected points
    (n = dP/du x dP/dv at pixel (i, j), from pixels (i, j), (i, j + 1), (i + 1, j))."""
    p = backproject(depth, K)
    du = p[:, :, :-1, 1:] - p[:, :, :-1, :-1]
    dv = p[:, :, 1:, :-1] - p[:, :, :-1, :-1]
    n = torch.cross(du, dv, dim=1)
    return n / n.norm(dim=1, keepdim=True).clamp_min(1e-12)


def normal_support(valid: torch.Tensor) -> torch.Tensor:
    """(B, H, W) bool -> (B, H-1, W-1): pixels whose normal uses only valid pixels."""
    return valid[:, :-1, :-1] & valid[:, :-1, 1:] & valid[:, 1:, :-1]


def weighted_mean(values: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """sum(w v) / sum(w), 0 when every weight is 0."""
    return (values * weights).sum() / weights.sum().clamp_min(1e-12)


class DepthCompletionLoss(nn.Module):
    """forward(pred, gt, object_mask, K) -> {'total', 'depth_mse', 'normal', 'object_rmse'}.

    The ground truth is clipped to the model's depth range; pixels with gt <= 0 are ignored.
    'object_rmse' (m, no gradient) is reported for the log.
    """

    def __init__(self, config: DepthLossConfig, depth_min: float, depth_max: float):
        super().__init__()
        self.config, self.depth_min, self.depth_max = config, depth_min, depth_max

    def forward(self, pred: torch.Tensor, gt: torch.Tensor, object_mask: torch.Tensor,
                K: torch.Tensor) -> dict[str, torch.Tensor]:
        if pred.shape != gt.shape or pred.ndim != 4 or pred.shape[1] != 1:
            raise ValueError(f"pred and gt must both be (B, 1, H, W), got {tuple(pred.shape)}, {tuple(gt.shape)}")
        c = self.config
        valid = gt[:, 0] > 0
        target = gt.clamp(self.depth_min, self.depth_max)
        objects = object_mask.bool() & valid
        weight = valid.float() * (1.0 + (c.object_weight - 1.0) * objects.float())
        sq = (pred - target)[:, 0].pow(2)
        mse = weighted_mean(sq, weight)
        cos = (surface_normals(pred, K) * surface_normals(target, K)).sum(dim=1)
        normal_weight = weight[:, :-1, :-1] * normal_support(valid).float()
        normal = weighted_mean(1.0 - cos, normal_weight)
        with torch.no_grad():
            object_rmse = weighted_mean(sq, objects.float()).sqrt()
        return {"total": c.w_depth * mse + c.w_normal * normal, "depth_mse": mse, "normal": normal,
                "object_rmse": object_rmse}
