"""KeyPose-style network: stacked stereo crops -> per-keypoint (u, v, disparity) in crop pixels.

    net = KeyPoseNet(get_keypose_config("cpu").model)
    out = net(stereo, category)      # stereo (B, 6, S, S) = [left, right] normalised crops
    out["uv"]                        # (B, K_max, 2) soft-argmax crop coordinates (x, y) in [0, S]
    out["disparity"]                 # (B, K_max) crop disparity x_left - x_right (crop pixels)
    out["spread"], out["disparity_spread"]   # (B, K_max) their variances under the heatmap (crop px^2)

A stride-4 stem and dilated residual blocks (StereoPose's BasicBlock / conv_bn_relu) feed, per
category and keypoint, a heatmap (softmax over the cells -> expected position) and a disparity
map (its expectation under the heatmap). The category's slice is taken; unused keypoints of
categories with fewer than K_max are ignored downstream. Buffers `canonical` (n_cat, K_max, 3)
and `mean_extents` (n_cat, 3) carry the category's mean keypoints and extents (metres) for the
pose fit; the trainer fills them from the train instances, so they ship inside model.pt.
"""
from __future__ import annotations

import torch
from torch import nn

from assets import CATEGORIES
from perception.baselines.keypose.keypoints import MAX_KEYPOINTS
from perception.baselines.keypose.config import KeyPoseModelConfig
from perception.stereopose.backbone import BasicBlock, conv_bn_relu

STRIDE = 4


def soft_argmax(logits: torch.Tensor, stride: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(B, K, h, w) logits -> (probabilities (B, K, h, w), expected (x, y) (B, K, 2) in input pixels
    (cell (i, j) centre = ((j + .5) stride, (i + .5) stride)), spread (B, K): E|p - mean|^2)."""
    b, k, h, w = logits.shape
    prob = logits.flatten(2).softmax(-1).view(b, k, h, w)
    xs = (torch.arange(w, device=logits.device, dtype=logits.dtype) + 0.5) * stride
    ys = (torch.arange(h, device=logits.device, dtype=logits.dtype) + 0.5) * stride
    px, py = prob.sum(2), prob.sum(3)                      # marginals (B, K, w), (B, K, h)
    mx, my = (px * xs).sum(-1), (py * ys).sum(-1)
    spread = (px * (xs - mx[..., None]) ** 2).sum(-1) + (py * (ys - my[..., None]) ** 2).sum(-1)
    return prob, torch.stack([mx, my], -1), spread


class KeyPoseNet(nn.Module):
    """See the module docstring."""

    def __init__(self, config: KeyPoseModelConfig):
        super().__init__()
        if config.crop_size % STRIDE:
            raise ValueError(f"crop_size must be a multiple of {STRIDE}, got {config.crop_size}")
        self.config = c = config
        self.stem = nn.Sequential(conv_bn_relu(6, c.width // 2, 3, stride=2), conv_bn_relu(c.width // 2, c.width, 3),
                                  conv_bn_relu(c.width, c.width, 3, stride=2))
        self.blocks = nn.Sequential(*(BasicBlock(c.width, c.width, 1, d) for d in c.dilations))
        self.head = conv_bn_relu(c.width, c.head_channels, 3)
        n = len(CATEGORIES) * MAX_KEYPOINTS
        self.heatmaps = nn.Conv2d(c.head_channels, n, 1)
        self.disparities = nn.Conv2d(c.head_channels, n, 1)
        nn.init.zeros_(self.disparities.weight)
        nn.init.zeros_(self.disparities.bias)
        self.register_buffer("canonical", torch.zeros(len(CATEGORIES), MAX_KEYPOINTS, 3))
        self.register_buffer("mean_extents", torch.zeros(len(CATEGORIES), 3))

    def forward(self, stereo: torch.Tensor, category: torch.Tensor) -> dict[str, torch.Tensor]:
        """{'uv' (B, K, 2), 'disparity' (B, K), 'spread' (B, K) in crop pixels (^2), 'heatmap' (B, K, h, w)}."""
        s = self.config.crop_size
        if stereo.ndim != 4 or stereo.shape[1:] != (6, s, s):
            raise ValueError(f"stereo must be (B, 6, {s}, {s}), got {tuple(stereo.shape)}")
        b = stereo.shape[0]
        if category.shape != (b,) or category.min() < 0 or category.max() >= len(CATEGORIES):
            raise ValueError(f"category must be (B={b},) ids in [0, {len(CATEGORIES)})")
        x = self.head(self.blocks(self.stem(stereo)))
        h, w = x.shape[2:]
        pick = category[:, None] * MAX_KEYPOINTS + torch.arange(MAX_KEYPOINTS, device=stereo.device)
        index = pick[:, :, None, None].expand(b, MAX_KEYPOINTS, h, w)
        logits = self.heatmaps(x).gather(1, index)
        disparity_map = self.disparities(x).gather(1, index) * s
        prob, uv, spread = soft_argmax(logits, STRIDE)
        disparity = (prob * disparity_map).sum((2, 3))
        disparity_spread = (prob * (disparity_map - disparity[..., None, None]) ** 2).sum((2, 3))
        return {"uv": uv, "disparity": disparity, "spread": spread, "disparity_spread": disparity_spread,
                "heatmap": prob}
