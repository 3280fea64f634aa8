"""Keypoint geometry between camera space and a pair of stereo crops (rectified rig, docs/design.md §frames).

A keypoint is (x, y) in left-crop pixels plus a crop disparity d = x_left - x_right. With boxes
(u0, v0, size) of side S (both share v0 and size), the full-image values are
u_l = u0_l + x scale, v = v0 + y scale, and the disparity in full-image pixels
D = (u0_l + x_l scale) - (u0_r + x_r scale) = (u0_l - u0_r) + d scale, scale = size / S;
triangulation: Z = fx b / D, X = (u_l - cx) Z / fx, Y = (v - cy) Z / fy.
"""
from __future__ import annotations

import numpy as np
import torch


def project_to_crops(points: np.ndarray, K: np.ndarray, baseline: float, box_left: np.ndarray,
                     box_right: np.ndarray, crop_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Camera points (k, 3) -> (left-crop (x, y) (k, 2), crop disparity (k,)), float32."""
    K = np.asarray(K, np.float64)
    p = np.asarray(points, np.float64)
    u_l = K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2]
    v = K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]
    u_r = K[0, 0] * (p[:, 0] - baseline) / p[:, 2] + K[0, 2]
    scale = float(box_left[2]) / crop_size
    x_l, y = (u_l - box_left[0]) / scale, (v - box_left[1]) / scale
    x_r = (u_r - box_right[0]) / scale
    return np.stack([x_l, y], 1).astype(np.float32), (x_l - x_r).astype(np.float32)


def triangulate_crops(uv: torch.Tensor, disparity: torch.Tensor, box_left: torch.Tensor, box_right: torch.Tensor,
                      K: torch.Tensor, baseline: torch.Tensor, crop_size: int,
                      min_disparity: float = 0.0) -> torch.Tensor:
    """(B, k, 2) left-crop (x, y) and (B, k) crop disparities -> (B, k, 3) camera points.

    Full-image disparities are clamped to >= `min_disparity` (px) when it is > 0 (training)."""
    scale = (box_left[:, 2] / crop_size)[:, None]
    u = box_left[:, None, 0] + uv[..., 0] * scale
    v = box_left[:, None, 1] + uv[..., 1] * scale
    full = (box_left[:, None, 0] - box_right[:, None, 0]) + disparity * scale
    if min_disparity > 0:
        full = full.clamp_min(min_disparity)
    fx, fy = K[:, None, 0, 0], K[:, None, 1, 1]
    z = fx * baseline[:, None] / full
    return torch.stack([(u - K[:, None, 0, 2]) * z / fx, (v - K[:, None, 1, 2]) * z / fy, z], -1)


def full_disparity(disparity: np.ndarray, box_left: np.ndarray, box_right: np.ndarray, crop_size: int) -> np.ndarray:
    """Crop disparities (k,) -> full-image disparities (px)."""
    return (float(box_left[0]) - float(box_right[0])) + np.asarray(disparity, np.float64) * (float(box_left[2]) / crop_size)
