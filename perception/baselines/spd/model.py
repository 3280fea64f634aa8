"""SPD-style network (Tian et al. 2020) on an RGB crop and the object's back-projected points.

    net = SPDNet(get_spd_config("cpu").model)
    out = net(rgb, uv, points, category)
    out["nocs"]            # (B, n, 3) NOCS of the n points = softmax(A) (P + D)

Inputs: rgb (B, 3, S, S) normalised crop; uv (B, n, 2) crop pixel coordinates (x, y) in [0, S]
of the points' pixels (pixel (i, j) has centre (j + .5, i + .5)); points (B, n, 3) camera points
centred and scaled (`spd_data.normalise_points`); category (B,) ids in CATEGORIES order.
The backbone/PSP, the prior encoder, the assignment and deformation heads and the category
priors are StereoPose's modules; only the instance branch differs (3D points instead of a
positional encoding, one view).
"""
from __future__ import annotations

import torch
from torch import nn

from assets import CATEGORIES
from perception.baselines.spd.config import SPDModelConfig
from perception.stereopose.backbone import PSPFeatures
from perception.stereopose.head import AssignmentHead, DeformationHead, PriorEncoder
from perception.stereopose.layers import crop_to_grid, gather_pixel_features, mlp
from perception.stereopose.model import category_priors

SURFACE = "nocs"


class PointInstanceEncoder(nn.Module):
    """Points (B, n, 3) + colour features (B, n, C) -> local (B, n, 2L), global (B, G).

    SPD: point MLP 3-64-64-64, colour 32-64, concatenated; global 128-128-1024 then mean pooling.
    """

    def __init__(self, feature_channels: int, local_dim: int, global_dim: int):
        super().__init__()
        self.geometry = mlp([3, local_dim, local_dim, local_dim])
        self.colour = mlp([feature_channels, local_dim])
        self.global_ = mlp([2 * local_dim, 2 * local_dim, global_dim])

    def forward(self, points: torch.Tensor, colour: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        local = torch.cat([self.geometry(points), self.colour(colour)], dim=-1)
        return local, self.global_(local).mean(dim=1)


class SPDNet(nn.Module):
    """See the module docstring."""

    def __init__(self, config: SPDModelConfig):
        super().__init__()
        if config.crop_size % config.backbone_stride:
            raise ValueError(f"crop_size {config.crop_size} must be a multiple of backbone_stride "
                             f"{config.backbone_stride}")
        if not 1 <= config.n_prior_points <= 1024:
            raise ValueError(f"n_prior_points must be in [1, 1024], got {config.n_prior_points}")
        self.config = c = config
        self.backbone = PSPFeatures(c.backbone_width, c.backbone_stride, psp_channels=c.psp_channels,
                                    decoder_channels=c.decoder_channels, feature_stride=c.feature_stride,
                                    feature_channels=c.feature_channels)
        self.instance = PointInstanceEncoder(c.feature_channels, c.local_dim, c.global_dim)
        self.prior = PriorEncoder(c.local_dim, c.global_dim)
        self.assign = AssignmentHead(2 * c.local_dim, c.global_dim, c.head_hidden, len(CATEGORIES),
                                     c.n_prior_points, (SURFACE,))
        self.deform = DeformationHead(c.local_dim, c.global_dim, c.head_hidden, len(CATEGORIES), c.deform_init_std)
        self.register_buffer("priors", torch.from_numpy(category_priors(c.n_prior_points)))

    def forward(self, rgb: torch.Tensor, uv: torch.Tensor, points: torch.Tensor,
                category: torch.Tensor) -> dict[str, torch.Tensor]:
        """{'nocs' (B, n, 3), 'logits'/'assign' (B, n, N), 'deformation'/'reconstruction'/'prior' (B, N, 3)}."""
        b, s = rgb.shape[0], self.config.crop_size
        if rgb.shape[1:] != (3, s, s):
            raise ValueError(f"rgb must be (B, 3, {s}, {s}), got {tuple(rgb.shape)}")
        if uv.ndim != 3 or uv.shape[0] != b or uv.shape[2] != 2 or points.shape != (*uv.shape[:2], 3):
            raise ValueError(f"uv must be (B={b}, n, 2) and points (B, n, 3), got {tuple(uv.shape)}, "
                             f"{tuple(points.shape)}")
        if category.shape != (b,):
            raise ValueError(f"category must be (B={b},), got {tuple(category.shape)}")
        colour = gather_pixel_features(self.backbone(rgb), crop_to_grid(uv, s))
        local, inst_global = self.instance(points, colour)
        prior = self.priors[category]
        prior_local, prior_global, extra = self.encode_prior(prior, local, points)
        deformation = self.deform(prior_local, prior_global, inst_global, category)
        reconstruction = prior + deformation
        logits = self.assign(local, inst_global, prior_global, category)[SURFACE]
        assignment = logits.softmax(dim=-1)
        return {"nocs": assignment @ reconstruction, "logits": logits, "assign": assignment,
                "deformation": deformation, "reconstruction": reconstruction, "prior": prior, **extra}

    def encode_prior(self, prior: torch.Tensor, local: torch.Tensor,
                     points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """(prior local (B, N, L), prior global (B, G), extra outputs) of the prior (B, N, 3).

        SPD encodes the prior alone; `local` (B, n, 2L) and `points` (B, n, 3) of the observed
        instance are there for models that adapt the prior to it (SGPA, `sgpa_model`).
        """
        prior_local, prior_global = self.prior(prior)
        return prior_local, prior_global, {}

    def forward_batch(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return self(batch["rgb"], batch["uv"], batch["points"], batch["category"])
