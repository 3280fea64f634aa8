"""StereoPoseNet: shared ResNet-18 + PSP per view -> parallax attention -> SPD-style head.

    net = StereoPoseNet(get_config("cpu"))
    out = net(left_rgb, right_rgb, left_uv, right_uv, category)
    out["left_front"]      # (B, M, 3) NOCS of the M sampled left pixels

Inputs: normalised crops (B, 3, S, S) that share rows and scale; `*_uv` (B, M, 2) crop pixel
coordinates (x, y) in [0, S] of the sampled mask pixels (pixel (i, j) has centre (j + .5, i + .5));
`category` (B,) ids in CATEGORIES order.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from assets import CATEGORIES, load_prior
from assets.pointsets import farthest_point_sample
from perception.stereopose.attention import ParallaxAttention
from perception.stereopose.backbone import PSPFeatures
from perception.stereopose.config import StereoPoseConfig, validate_config
from perception.stereopose.head import PriorDeformationHead
from perception.stereopose.layers import crop_to_grid, gather_pixel_features, mlp


def category_priors(n_points: int) -> np.ndarray:
    """(n_cat, n_points, 3) float32 mean priors in CATEGORIES order, farthest-point subsampled
    (deterministically, from point 0) when n_points < 1024."""
    priors = []
    for name in CATEGORIES:
        prior = load_prior(name)
        if n_points < len(prior):
            prior = prior[farthest_point_sample(prior.astype(np.float64), n_points)]
        priors.append(prior)
    return np.stack(priors).astype(np.float32)


class StereoPoseNet(nn.Module):
    """The StereoPose network (paper §III) for one configuration; see the module docstring."""

    def __init__(self, config: StereoPoseConfig):
        super().__init__()
        validate_config(config)
        m = config.model
        self.config = config
        self.backbone = PSPFeatures(m.backbone_width, m.backbone_stride, m.psp_bins, m.psp_channels,
                                    m.decoder_channels, m.feature_stride, m.feature_channels)
        self.attention = (ParallaxAttention(m.feature_channels, m.attention_channels, m.attention_normalise,
                                            m.valid_mask, m.valid_threshold)
                          if m.parallax_attention else None)
        self.head = PriorDeformationHead(m.feature_channels, m.local_dim, m.global_dim, m.head_hidden,
                                         len(CATEGORIES), m.n_prior_points, m.pos_frequencies, m.back_view,
                                         m.deform_init_std)
        # view-canonical mugs (perception.stereopose.yaw): yaw logits from both views' instance globals
        self.yaw = mlp([2 * m.global_dim, m.head_hidden[1], m.yaw_bins], last_relu=False) if m.yaw_head else None
        self.register_buffer("priors", torch.from_numpy(category_priors(m.n_prior_points)))

    @property
    def surfaces(self) -> tuple[str, ...]:
        """('front', 'back'), or ('front',) with the back view switched off."""
        return self.head.surfaces

    def features(self, left_rgb: torch.Tensor, right_rgb: torch.Tensor):
        """Per-pixel features of both views, fused when attention is on: (F_l, F_r, extras)."""
        s = self.config.model.crop_size
        if left_rgb.shape != right_rgb.shape or left_rgb.shape[1:] != (3, s, s):
            raise ValueError(f"crops must both be (B, 3, {s}, {s}), got {tuple(left_rgb.shape)}, "
                             f"{tuple(right_rgb.shape)}")
        both = self.backbone(torch.cat([left_rgb, right_rgb], dim=0))
        feat_l, feat_r = both.chunk(2, dim=0)
        if self.attention is None:
            return feat_l, feat_r, {}
        return self.attention(feat_l, feat_r)

    def forward(self, left_rgb: torch.Tensor, right_rgb: torch.Tensor, left_uv: torch.Tensor,
                right_uv: torch.Tensor, category: torch.Tensor) -> dict[str, torch.Tensor]:
        """Output dict: '{left,right}_{front,back}' (B, M, 3) NOCS, 'assign_*' (B, M, N),
        'deformation', 'reconstruction', 'prior' (B, N, 3), 'yaw_logits' (B, K) with model.yaw_head,
        and attention extras if on."""
        b = left_rgb.shape[0]
        for name, uv in (("left_uv", left_uv), ("right_uv", right_uv)):
            if uv.ndim != 3 or uv.shape[0] != b or uv.shape[2] != 2:
                raise ValueError(f"{name} must be (B={b}, M, 2), got {tuple(uv.shape)}")
        if category.shape != (b,):
            raise ValueError(f"category must be (B={b},), got {tuple(category.shape)}")
        feat_l, feat_r, extras = self.features(left_rgb, right_rgb)
        s = self.config.model.crop_size
        grid_l, grid_r = crop_to_grid(left_uv, s), crop_to_grid(right_uv, s)
        prior = self.priors[category]
        out = self.head(gather_pixel_features(feat_l, grid_l), gather_pixel_features(feat_r, grid_r),
                        grid_l, grid_r, prior, category)
        out["prior"] = prior
        if self.yaw is not None:
            out["yaw_logits"] = self.yaw(torch.cat([out["global_left"], out["global_right"]], dim=-1))
        out.update(extras)
        return out

    def forward_batch(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """forward() on a loader batch (see perception.stereopose.data.collate)."""
        return self(batch["left_rgb"], batch["right_rgb"], batch["left_uv"], batch["right_uv"], batch["category"])


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
