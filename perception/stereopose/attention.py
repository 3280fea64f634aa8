"""Parallax attention (PASSRnet / iPASSR style; StereoPose eqs. 7-8) between rectified views.

Rows of the left and right feature maps are the same epipolar lines, so attention is row-wise:
for every row, a W x W score between left and right columns. Shapes: features (B, C, H, W);
attention maps (B, H, W, W) with A_r2l[b, h, i, j] = weight of right column j for left column i.
"""
from __future__ import annotations

import math

import torch
from torch import nn


def whiten_rows(x: torch.Tensor, normalise: bool = True, eps: float = 1e-5) -> torch.Tensor:
    """(B, C, H, W) features minus their per-row mean over W (iPASSR); optionally / per-row std."""
    if x.ndim != 4:
        raise ValueError(f"features must be (B, C, H, W), got {tuple(x.shape)}")
    x = x - x.mean(dim=3, keepdim=True)
    if normalise:
        x = x / (x.pow(2).mean(dim=3, keepdim=True) + eps).sqrt()
    return x


def parallax_attention_maps(query: torch.Tensor, key: torch.Tensor,
                            scale: float | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Row-wise attention from left queries (B, C, H, W) and right keys (B, C, H, W).

    score[b, h] = Q[b, :, h, :]^T K[b, :, h, :] * scale, a (B*H) x W x W batched matmul;
    A_r2l = softmax(score, -1) (left column -> distribution over right columns) and
    A_l2r = softmax(score^T, -1). `scale` defaults to 1 / sqrt(C). Returns (A_r2l, A_l2r),
    each (B, H, W, W).
    """
    if query.shape != key.shape or query.ndim != 4:
        raise ValueError(f"query and key must be equal (B, C, H, W), got {tuple(query.shape)}, {tuple(key.shape)}")
    b, c, h, w = query.shape
    scale = 1.0 / math.sqrt(c) if scale is None else scale
    q = query.permute(0, 2, 3, 1).reshape(b * h, w, c)
    k = key.permute(0, 2, 1, 3).reshape(b * h, c, w)
    score = torch.bmm(q, k).mul(scale).view(b, h, w, w)
    return score.softmax(dim=-1), score.transpose(-1, -2).softmax(dim=-1)


def warp_with_attention(attention: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
    """Warp (B, C, H, W) source features through (B, H, W_t, W_s) attention -> (B, C, H, W_t)."""
    b, c, h, w = features.shape
    if attention.shape[:2] != (b, h) or attention.shape[-1] != w:
        raise ValueError(f"attention {tuple(attention.shape)} does not fit features {tuple(features.shape)}")
    src = features.permute(0, 2, 3, 1)                      # (B, H, W_s, C)
    return torch.matmul(attention, src).permute(0, 3, 1, 2)  # (B, C, H, W_t)


def valid_mask(attention_other_to_this: torch.Tensor, mode: str = "soft",
               threshold: float = 0.1) -> torch.Tensor:
    """(B, 1, H, W) visibility of this view's columns in the other view.

    `attention_other_to_this` (B, H, W_other, W_this) is the map that warps this view's features
    to the other view (A_l2r for the left view); the mass a column of this view receives is its
    column sum. 'hard': mass > threshold (PASSRnet); 'soft': tanh(5 * mass) (iPASSR).
    """
    mass = attention_other_to_this.sum(dim=-2).unsqueeze(1)
    if mode == "hard":
        return (mass > threshold).to(mass.dtype)
    if mode == "soft":
        return torch.tanh(5.0 * mass)
    raise ValueError(f"valid mask mode must be 'soft' or 'hard', got {mode!r}")


class ParallaxAttention(nn.Module):
    """Fuses each view's features with the other view's, warped by parallax attention.

    forward(F_l, F_r) -> (fused_l, fused_r, extras), all features (B, C, H, W); extras holds
    the attention maps and valid masks. Fusion: F + MLP([F, V * F_warped, V]) with 1x1 convs,
    the same weights for both views. Q = conv(F_l), K = conv(F_r); the transposed score gives
    the left-to-right direction (paper eq. 7).
    """

    def __init__(self, channels: int, attention_channels: int = 32, normalise: bool = True,
                 mask_mode: str = "soft", threshold: float = 0.1):
        super().__init__()
        self.query = nn.Conv2d(channels, attention_channels, 1)
        self.key = nn.Conv2d(channels, attention_channels, 1)
        self.normalise, self.mask_mode, self.threshold = normalise, mask_mode, threshold
        self.fuse = nn.Sequential(nn.Conv2d(2 * channels + 1, channels, 1), nn.BatchNorm2d(channels),
                                  nn.ReLU(inplace=True), nn.Conv2d(channels, channels, 1))

    def attention(self, left: torch.Tensor, right: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(A_r2l, A_l2r), each (B, H, W, W)."""
        q = whiten_rows(self.query(left), self.normalise)
        k = whiten_rows(self.key(right), self.normalise)
        return parallax_attention_maps(q, k)

    def forward(self, left: torch.Tensor, right: torch.Tensor):
        if left.shape != right.shape:
            raise ValueError(f"left and right features differ: {tuple(left.shape)} vs {tuple(right.shape)}")
        a_r2l, a_l2r = self.attention(left, right)
        right_to_left = warp_with_attention(a_r2l, right)
        left_to_right = warp_with_attention(a_l2r, left)
        v_left = valid_mask(a_l2r, self.mask_mode, self.threshold)
        v_right = valid_mask(a_r2l, self.mask_mode, self.threshold)
        fused_left = left + self.fuse(torch.cat([left, v_left * right_to_left, v_left], dim=1))
        fused_right = right + self.fuse(torch.cat([right, v_right * left_to_right, v_right], dim=1))
        extras = {"attention_r2l": a_r2l, "attention_l2r": a_l2r, "valid_left": v_left, "valid_right": v_right}
        return fused_left, fused_right, extras
