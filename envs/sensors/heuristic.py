"""A fast stand-in for the active-stereo sensor: ground-truth depth broken on glass by rule.

On object pixels, blobs of missing depth (probability `missing`) and elsewhere the depth of the
surface behind the glass (what a stereo sensor tends to lock onto), both perturbed by noise;
elsewhere ground truth with depth-proportional noise.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class HeuristicConfig:
    missing: float = 0.45
    """Fraction of glass pixels with no reading."""
    blob_cells: int = 24
    """Missing regions come from thresholded noise on a grid this coarse (per image width)."""
    noise: float = 0.002
    """Depth noise standard deviation at 1 m (m), growing with depth squared."""


def heuristic_depth(depth_gt: np.ndarray, background_depth: np.ndarray, mask: np.ndarray,
                    rng: np.random.Generator, config: HeuristicConfig = HeuristicConfig()) -> np.ndarray:
    """(H, W) float32 sensor depth from ground truth (H, W), see-through depth and the instance mask."""
    h, w = depth_gt.shape
    glass = mask > 0
    cells = max(2, config.blob_cells)
    coarse = rng.random((max(2, cells * h // w), cells)).astype(np.float32)
    blobs = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC) < config.missing
    depth = np.where(glass, background_depth, depth_gt).astype(np.float32)
    depth = depth + rng.normal(0.0, 1.0, depth.shape).astype(np.float32) * config.noise * depth**2
    depth[glass & blobs] = 0.0
    depth[depth_gt <= 0] = 0.0
    return np.maximum(depth, 0.0).astype(np.float32)
