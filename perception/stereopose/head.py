"""SPD-style prior-deformation head extended to stereo and to front/back NOCS (paper §III-A/B).

P (N, 3) is the category mean prior; the head predicts a deformation D (P' = P + D) and, per
view and surface, an assignment A (M x N, softmax over the prior points) so that NOCS = A P'.
SPD's 3D point branch is replaced by a positional encoding of the pixel's normalised crop
coordinates (we have no depth); the colour branch takes the (fused) per-pixel image features.
"""
from __future__ import annotations

import torch
from torch import nn

from perception.stereopose.layers import (BroadcastConcatLinear, CategorySliceLinear, mlp,
                                          positional_encoding)


class InstanceEncoder(nn.Module):
    """Pixel features (B, M, C) + grid coords (B, M, 2) -> local (B, M, 2L), global (B, G)."""

    def __init__(self, feature_channels: int, local_dim: int, global_dim: int, pos_frequencies: int):
        super().__init__()
        self.pos_frequencies = pos_frequencies
        self.colour = mlp([feature_channels, local_dim])
        self.position = mlp([2 + 4 * pos_frequencies, local_dim, local_dim, local_dim])
        self.global_ = mlp([2 * local_dim, 2 * local_dim, global_dim])

    def forward(self, pixel_features: torch.Tensor, grid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        local = torch.cat([self.colour(pixel_features),
                           self.position(positional_encoding(grid, self.pos_frequencies))], dim=-1)
        return local, self.global_(local).mean(dim=1)


class PriorEncoder(nn.Module):
    """Prior points (B, N, 3) -> local (B, N, L), global (B, G) (SPD: 3-64-64-64, -128-1024)."""

    def __init__(self, local_dim: int, global_dim: int):
        super().__init__()
        self.local = mlp([3, local_dim, local_dim, local_dim])
        self.global_ = mlp([local_dim, 2 * local_dim, global_dim])

    def forward(self, prior: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        local = self.local(prior)
        return local, self.global_(local).mean(dim=1)


class AssignmentHead(nn.Module):
    """[inst local, inst global, prior global] -> h1 -> h2 -> N logits per surface (category slice).

    The trunk is shared by the front and back surfaces (and by both views); each surface has its
    own last layer.
    """

    def __init__(self, local_dim: int, global_dim: int, hidden: tuple[int, int], n_categories: int,
                 n_prior: int, surfaces: tuple[str, ...]):
        super().__init__()
        self.first = BroadcastConcatLinear(local_dim, [global_dim, global_dim], hidden[0])
        self.trunk = nn.Sequential(nn.ReLU(inplace=True), nn.Linear(hidden[0], hidden[1]), nn.ReLU(inplace=True))
        self.last = nn.ModuleDict({s: CategorySliceLinear(hidden[1], n_categories, n_prior) for s in surfaces})

    def forward(self, local: torch.Tensor, inst_global: torch.Tensor, prior_global: torch.Tensor,
                category: torch.Tensor) -> dict[str, torch.Tensor]:
        """{surface: (B, M, N) logits}."""
        h = self.trunk(self.first(local, [inst_global, prior_global]))
        return {s: last(h, category) for s, last in self.last.items()}


class DeformationHead(nn.Module):
    """[prior local, prior global, inst global] -> h1 -> h2 -> 3 per prior point (category slice)."""

    def __init__(self, local_dim: int, global_dim: int, hidden: tuple[int, int], n_categories: int,
                 init_std: float):
        super().__init__()
        self.first = BroadcastConcatLinear(local_dim, [global_dim, global_dim], hidden[0])
        self.trunk = nn.Sequential(nn.ReLU(inplace=True), nn.Linear(hidden[0], hidden[1]), nn.ReLU(inplace=True))
        self.last = CategorySliceLinear(hidden[1], n_categories, 3)
        nn.init.normal_(self.last.linear.weight, 0.0, init_std)
        nn.init.zeros_(self.last.linear.bias)

    def forward(self, prior_local: torch.Tensor, prior_global: torch.Tensor, inst_global: torch.Tensor,
                category: torch.Tensor) -> torch.Tensor:
        """(B, N, 3) deformation D."""
        return self.last(self.trunk(self.first(prior_local, [prior_global, inst_global])), category)


class PriorDeformationHead(nn.Module):
    """Stereo SPD head: per-view pixel features -> D, P' and NOCS for M pixels per view/surface.

    forward(pix_left (B, M, C), pix_right (B, M, C), grid_left (B, M, 2), grid_right (B, M, 2),
    prior (B, N, 3), category (B,)) -> dict with 'deformation', 'reconstruction' (B, N, 3) and
    for each view v in (left, right) and surface s in (front[, back]): '{v}_{s}' (B, M, 3) NOCS
    and 'assign_{v}_{s}' (B, M, N) soft assignment (rows sum to 1; 'logits_{v}_{s}' before the
    softmax), and 'global_{v}' (B, G) the instance global features. The deformation sees the instance global
    feature averaged over both views; each view's assignment sees its own.
    """

    def __init__(self, feature_channels: int, local_dim: int, global_dim: int, hidden: tuple[int, int],
                 n_categories: int, n_prior: int, pos_frequencies: int, back_view: bool,
                 deform_init_std: float):
        super().__init__()
        self.surfaces = ("front", "back") if back_view else ("front",)
        self.instance = InstanceEncoder(feature_channels, local_dim, global_dim, pos_frequencies)
        self.prior = PriorEncoder(local_dim, global_dim)
        self.assign = AssignmentHead(2 * local_dim, global_dim, hidden, n_categories, n_prior, self.surfaces)
        self.deform = DeformationHead(local_dim, global_dim, hidden, n_categories, deform_init_std)

    def forward(self, pix_left: torch.Tensor, pix_right: torch.Tensor, grid_left: torch.Tensor,
                grid_right: torch.Tensor, prior: torch.Tensor, category: torch.Tensor) -> dict[str, torch.Tensor]:
        local_l, global_l = self.instance(pix_left, grid_left)
        local_r, global_r = self.instance(pix_right, grid_right)
        prior_local, prior_global = self.prior(prior)
        deformation = self.deform(prior_local, prior_global, 0.5 * (global_l + global_r), category)
        reconstruction = prior + deformation
        out = {"deformation": deformation, "reconstruction": reconstruction,
               "global_left": global_l, "global_right": global_r}
        for view, local, glob in (("left", local_l, global_l), ("right", local_r, global_r)):
            for surface, logits in self.assign(local, glob, prior_global, category).items():
                assignment = logits.softmax(dim=-1)
                out[f"logits_{view}_{surface}"] = logits
                out[f"assign_{view}_{surface}"] = assignment
                out[f"{view}_{surface}"] = assignment @ reconstruction
        return out
