"""Per-pixel training targets of one view from its instance mask and slot categories.

    classes = class_map(mask, category)          # (H, W) int64: 0 background, 1 + category id
    boundary = boundary_map(mask, radius=1)      # (H, W) bool
"""
from __future__ import annotations

import cv2
import numpy as np


def class_map(mask: np.ndarray, category: np.ndarray) -> np.ndarray:
    """(H, W) uint8 instance mask + (K_max,) slot categories (−1 empty) -> (H, W) int64 classes:
    0 background, 1 + category id on slot i's pixels; a slot with no category counts as background."""
    lut = np.zeros(256, np.int64)
    for slot, cat in enumerate(np.asarray(category), start=1):
        if cat >= 0:
            lut[slot] = int(cat) + 1
    return lut[np.asarray(mask, np.uint8)]


def boundary_map(mask: np.ndarray, radius: int = 1) -> np.ndarray:
    """(H, W) bool: object pixels with a different label (another object or background) within
    `radius` pixels (Chebyshev distance); radius 0 gives no boundary."""
    mask = np.asarray(mask, np.uint8)
    if radius <= 0:
        return np.zeros(mask.shape, bool)
    kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    high = cv2.dilate(mask, kernel, borderType=cv2.BORDER_REPLICATE)
    low = cv2.erode(mask, kernel, borderType=cv2.BORDER_REPLICATE)
    return (mask > 0) & ((high != mask) | (low != mask))
