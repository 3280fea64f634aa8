"""The detection input of the observation: instance masks from the renderer, optionally perturbed.

Like KeyPose and StereoPose, estimators are given the object regions; `mask_noise_px` > 0 makes
that detection imperfect by eroding or dilating each instance's mask by a random number of pixels.
"""
from __future__ import annotations

import cv2
import numpy as np


def remap_slots(mask: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """Replace renderer ids (k + 1 for the k-th rendered object) by env slots `slots[k]` (uint8)."""
    lookup = np.zeros(256, np.uint8)
    lookup[1:len(slots) + 1] = slots
    return lookup[mask]


def perturb_masks(mask: np.ndarray, max_px: int, rng: np.random.Generator) -> np.ndarray:
    """Erode or dilate every instance of `mask` (H, W) uint8 by up to `max_px` pixels."""
    if max_px <= 0:
        return mask
    out = np.zeros_like(mask)
    for slot in np.unique(mask[mask > 0]):
        amount = int(rng.integers(-max_px, max_px + 1))
        region = (mask == slot).astype(np.uint8)
        if amount:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * abs(amount) + 1,) * 2)
            region = (cv2.dilate if amount > 0 else cv2.erode)(region, kernel)
        out[(region > 0) & ((out == 0) | (mask == slot))] = slot
    return out
