"""Point-wise building blocks of the SPD-style head (pure tensor functions and small modules).

Point tensors are (B, P, D): P points of D channels; a Linear on the last axis equals SPD's
Conv1d with kernel 1.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def positional_encoding(coords: torch.Tensor, frequencies: int) -> torch.Tensor:
    """(B, P, 2) coordinates in [-1, 1] -> (B, P, 2 + 4 * frequencies) [x, sin/cos(2^k pi x)]."""
    if coords.shape[-1] != 2:
        raise ValueError(f"coords must end in 2, got {tuple(coords.shape)}")
    parts = [coords]
    for k in range(frequencies):
        angle = coords * (math.pi * 2.0 ** k)
        parts += [torch.sin(angle), torch.cos(angle)]
    return torch.cat(parts, dim=-1)


def crop_to_grid(uv: torch.Tensor, crop_size: int) -> torch.Tensor:
    """Crop pixel coordinates (x, y) in [0, S] (centre of pixel (i, j) = (j + .5, i + .5)) -> [-1, 1]."""
    return uv * (2.0 / crop_size) - 1.0


def gather_pixel_features(features: torch.Tensor, grid: torch.Tensor) -> torch.Tensor:
    """Bilinear features (B, C, h, w) at (B, P, 2) grid coordinates in [-1, 1] -> (B, P, C).

    The feature map covers the crop exactly (align_corners=False), so any feature stride works.
    """
    if features.ndim != 4 or grid.ndim != 3 or grid.shape[0] != features.shape[0] or grid.shape[2] != 2:
        raise ValueError(f"features (B, C, h, w) and grid (B, P, 2) expected, got "
                         f"{tuple(features.shape)}, {tuple(grid.shape)}")
    sampled = F.grid_sample(features, grid.unsqueeze(1), mode="bilinear", padding_mode="border",
                            align_corners=False)   # (B, C, 1, P)
    return sampled.squeeze(2).transpose(1, 2)


def mlp(dims: list[int], last_relu: bool = True) -> nn.Sequential:
    """Linear layers dims[0] -> ... -> dims[-1] with ReLU between (and after the last if asked)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        layers.append(nn.Linear(a, b))
        if last_relu or i < len(dims) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class BroadcastConcatLinear(nn.Module):
    """Linear layer on [per-point x (B, P, D), global g_1 (B, G_1), ...] concatenated per point.

    Same function and parameters as concatenating the repeated globals (SPD), but the global part
    is computed once per sample instead of once per point.
    """

    def __init__(self, point_dim: int, global_dims: list[int], out_dim: int):
        super().__init__()
        self.point_dim = point_dim
        self.global_dims = list(global_dims)
        self.linear = nn.Linear(point_dim + sum(global_dims), out_dim)

    def forward(self, points: torch.Tensor, globals_: list[torch.Tensor]) -> torch.Tensor:
        if points.shape[-1] != self.point_dim or [g.shape[-1] for g in globals_] != self.global_dims:
            raise ValueError(f"expected point dim {self.point_dim} and globals {self.global_dims}")
        w = self.linear.weight
        per_point = points @ w[:, :self.point_dim].t()
        per_sample = torch.cat(globals_, dim=-1) @ w[:, self.point_dim:].t() + self.linear.bias
        return per_point + per_sample.unsqueeze(1)


class CategorySliceLinear(nn.Module):
    """Linear layer to n_cat * out outputs of which each sample keeps its category's slice.

    forward(x (B, P, D), category (B,)) -> (B, P, out); only the kept slice is computed.
    """

    def __init__(self, in_dim: int, n_categories: int, out_dim: int):
        super().__init__()
        self.n_categories, self.out_dim = n_categories, out_dim
        self.linear = nn.Linear(in_dim, n_categories * out_dim)

    def forward(self, x: torch.Tensor, category: torch.Tensor) -> torch.Tensor:
        if category.min() < 0 or category.max() >= self.n_categories:
            raise ValueError(f"category ids must be in [0, {self.n_categories}), got {category.tolist()}")
        w = self.linear.weight.view(self.n_categories, self.out_dim, -1)[category]   # (B, out, D)
        b = self.linear.bias.view(self.n_categories, self.out_dim)[category]          # (B, out)
        return torch.einsum("bpd,bod->bpo", x, w) + b.unsqueeze(1)
