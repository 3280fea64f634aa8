"""Stereo geometry on batched tensors: crop <-> full-image pixels, fundamental matrix, residuals.

Convention (docs/design.md §frames): (R, t) map left-camera coordinates to right-camera coordinates,
X_r = R X_l + t; our rig has R = I and t = (-baseline, 0, 0).
"""
from __future__ import annotations

import torch


def crop_to_image(uv: torch.Tensor, crop: torch.Tensor, crop_size: int) -> torch.Tensor:
    """Crop pixel coords (B, P, 2) in [0, S] -> full-image pixels, crop (B, 3) = (u0, v0, size)."""
    if crop.ndim != 2 or crop.shape[1] != 3 or uv.shape[0] != crop.shape[0]:
        raise ValueError(f"crop must be (B, 3) matching uv (B, P, 2), got {tuple(crop.shape)}, {tuple(uv.shape)}")
    scale = (crop[:, 2] / crop_size)[:, None, None]
    return crop[:, None, :2] + uv * scale


def skew(t: torch.Tensor) -> torch.Tensor:
    """(B, 3) vectors -> (B, 3, 3) cross-product matrices [t]x with [t]x v = t x v."""
    zero = torch.zeros_like(t[:, 0])
    return torch.stack([torch.stack([zero, -t[:, 2], t[:, 1]], -1),
                        torch.stack([t[:, 2], zero, -t[:, 0]], -1),
                        torch.stack([-t[:, 1], t[:, 0], zero], -1)], dim=1)


def fundamental_matrix(K_left: torch.Tensor, K_right: torch.Tensor, R: torch.Tensor,
                       t: torch.Tensor) -> torch.Tensor:
    """(B, 3, 3) F with p_r^T F p_l = 0 for homogeneous pixels, F = K_r^-T [t]x R K_l^-1.

    For R = I this is the paper's p_l^T K^-T [t]x R K^-1 p_r up to sign ([t]x is skew).
    """
    return torch.linalg.inv(K_right).transpose(1, 2) @ skew(t) @ R @ torch.linalg.inv(K_left)


def rectified_extrinsics(baseline: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(R (B, 3, 3), t (B, 3)) of our rig: right camera = left shifted by +baseline along x."""
    b = baseline.shape[0]
    R = torch.eye(3, dtype=baseline.dtype, device=baseline.device).expand(b, 3, 3)
    t = torch.zeros(b, 3, dtype=baseline.dtype, device=baseline.device)
    t[:, 0] = -baseline
    return R, t


def epipolar_distance(p_left: torch.Tensor, p_right: torch.Tensor, F: torch.Tensor,
                      eps: float = 1e-9) -> torch.Tensor:
    """Signed distance (B, P) in pixels of p_right (B, P, 2) from the epipolar line F p_left.

    For a rectified pair this is v_right - v_left (up to sign), so the residual is in pixels.
    F is first scaled to unit norm (the distance does not depend on its scale).
    """
    F = F / F.flatten(1).norm(dim=1).clamp_min(1e-30)[:, None, None]
    ones = torch.ones_like(p_left[..., :1])
    hl = torch.cat([p_left, ones], dim=-1)
    hr = torch.cat([p_right, ones], dim=-1)
    lines = hl @ F.transpose(1, 2)                      # (B, P, 3): F p_l for every point
    algebraic = (lines * hr).sum(dim=-1)
    return algebraic / (lines[..., :2].pow(2).sum(dim=-1) + eps).sqrt()
