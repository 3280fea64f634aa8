"""An active-stereo depth sensor like the RealSense D415: a dot projector, two IR cameras 55 mm
apart (the left one at the left RGB camera, so depth is registered to it) and semi-global block
matching. Glass breaks it physically: the pattern seen through glass is refracted, so matches
are missing or wrong.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class ActiveStereoConfig:
    """Matcher and camera settings (defaults after SAPIEN's D415 model)."""

    num_disparities: int | None = None
    """Disparity search range (multiple of 16); None = 128 at 640 px width, scaled with the width."""
    block_size: int = 7
    p1: int = 8 * 7 * 7
    """SGBM smoothness penalty for disparity changes of 1."""
    p2: int = 32 * 7 * 7
    """SGBM smoothness penalty for larger disparity changes."""
    uniqueness: int = 15
    disp12_max_diff: int = 1
    """Left-right consistency check tolerance (px)."""
    speckle_window: int = 100
    speckle_range: int = 2
    median: int = 3
    """Median filter size applied to the disparity (0 = none)."""
    min_depth: float = 0.2
    max_depth: float = 10.0
    noise_sigma: float = 2.0
    """IR camera read noise (8-bit grey levels)."""
    white_percentile: float = 99.5
    """Auto-exposure: this percentile of the left IR image maps to grey level 230."""


def ir_exposure(ir_left_linear: np.ndarray, config: ActiveStereoConfig) -> float:
    """Exposure gain shared by both IR cameras, from the left IR image (H, W, 3) linear."""
    white = float(np.percentile(ir_left_linear.mean(-1), config.white_percentile))
    return 230.0 / max(white, 1e-6)


def ir_to_uint8(ir_linear: np.ndarray, gain: float, rng: np.random.Generator,
                config: ActiveStereoConfig) -> np.ndarray:
    """(H, W) uint8 IR image from a linear render (H, W, 3): grey, exposed, with read noise."""
    grey = ir_linear.mean(-1) * gain
    grey = grey + rng.normal(0.0, config.noise_sigma, grey.shape)
    return np.clip(np.round(grey), 0, 255).astype(np.uint8)


def disparity_range(config: ActiveStereoConfig, width: int) -> int:
    """The matcher's disparity range for images `width` pixels wide (a multiple of 16)."""
    wanted = config.num_disparities or 16 * max(1, round(128 * width / 640 / 16))
    largest = 16 * ((width - config.block_size // 2 - 1) // 16)
    if largest < 16:
        raise ValueError(f"IR images {width} px wide are too narrow for stereo matching")
    return int(min(wanted, largest))


def sgbm_disparity(ir_left: np.ndarray, ir_right: np.ndarray, config: ActiveStereoConfig) -> np.ndarray:
    """(H, W) float32 disparity in pixels of the left image; <= 0 where invalid."""
    if ir_left.shape != ir_right.shape or ir_left.ndim != 2:
        raise ValueError(f"IR images must be equal (H, W) arrays, got {ir_left.shape} and {ir_right.shape}")
    matcher = cv2.StereoSGBM_create(
        minDisparity=0, numDisparities=disparity_range(config, ir_left.shape[1]), blockSize=config.block_size,
        P1=config.p1, P2=config.p2, disp12MaxDiff=config.disp12_max_diff, uniquenessRatio=config.uniqueness,
        speckleWindowSize=config.speckle_window, speckleRange=config.speckle_range, mode=cv2.STEREO_SGBM_MODE_SGBM)
    disparity = matcher.compute(ir_left, ir_right).astype(np.float32) / 16.0
    if config.median:
        invalid = disparity <= 0
        disparity = cv2.medianBlur(disparity, config.median)
        disparity[invalid] = 0.0
    return disparity


def disparity_to_depth(disparity: np.ndarray, fx: float, baseline: float, config: ActiveStereoConfig) -> np.ndarray:
    """(H, W) float32 depth (m), 0 where the disparity is invalid or the depth out of range."""
    with np.errstate(divide="ignore"):
        depth = np.where(disparity > 0, fx * baseline / disparity, 0.0)
    depth[(depth < config.min_depth) | (depth > config.max_depth)] = 0.0
    return depth.astype(np.float32)
