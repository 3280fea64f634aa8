"""KeyPose loss: per-keypoint L1 on (u, v) and disparity (crop pixels / S), L1 on the
triangulated 3D keypoints (m), a small heatmap-spread term; the minimum over the category's
equivalent keypoint orderings (cyclic shifts of a cup's rim points) is taken per sample.
"""
from __future__ import annotations

import torch
from torch import nn

from perception.baselines.keypose.keypoints import padded_orderings
from perception.baselines.keypose.config import KeyPoseLossConfig
from perception.baselines.keypose.stereo_keypoints import triangulate_crops


class KeyPoseLoss(nn.Module):
    """forward(outputs, batch) -> {'total', 'uv', 'disparity', 'point_3d', 'spread'} scalars."""

    def __init__(self, config: KeyPoseLossConfig, crop_size: int):
        super().__init__()
        self.config, self.crop_size = config, crop_size
        self.register_buffer("orders", torch.from_numpy(padded_orderings()))   # (n_cat, O, K)

    def forward(self, out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        c, s = self.config, float(self.crop_size)
        orders = self.orders[batch["category"]]                               # (B, O, K)
        b, o, k = orders.shape

        def permuted(x: torch.Tensor) -> torch.Tensor:                          # (B, K, ...) -> (B, O, K, ...)
            idx = orders.reshape(b, o * k, *([1] * (x.ndim - 2))).expand(b, o * k, *x.shape[2:])
            return x.gather(1, idx).reshape(b, o, k, *x.shape[2:])

        pred_3d = triangulate_crops(out["uv"], out["disparity"], batch["crop_left"], batch["crop_right"], batch["K"],
                                    batch["baseline"], self.crop_size, c.min_disparity)
        err_uv = (out["uv"][:, None] - permuted(batch["uv"])).abs().sum(-1) / s          # (B, O, K)
        err_d = (out["disparity"][:, None] - permuted(batch["disparity"])).abs() / s
        err_3d = (pred_3d[:, None] - permuted(batch["points"])).abs().sum(-1)
        valid = batch["valid"].float()[:, None]                                          # (B, 1, K)
        count = valid.sum(-1).clamp_min(1.0)

        def per_order(err: torch.Tensor) -> torch.Tensor:
            return (err * valid).sum(-1) / count                                        # (B, O)

        parts = {"uv": per_order(err_uv), "disparity": per_order(err_d), "point_3d": per_order(err_3d)}
        combined = c.w_uv * parts["uv"] + c.w_disparity * parts["disparity"] + c.w_3d * parts["point_3d"]
        best = combined.argmin(1, keepdim=True)
        terms = {k: v.gather(1, best).mean() for k, v in parts.items()}
        terms["spread"] = ((out["spread"] / s ** 2) * batch["valid"].float()).sum(-1).div(count[:, 0]).mean()
        terms["total"] = combined.gather(1, best).mean() + c.w_spread * terms["spread"]
        return terms
