"""The detection input of the observation: instance masks from the renderer, optionally perturbed,
or from the trained segmenter (`masks="learned"`).

Like KeyPose and StereoPose, estimators are given the object regions; `mask_noise_px` > 0 makes
that detection imperfect by eroding or dilating each instance's mask by a random number of pixels.
With the segmenter, the masks, slots and categories are its own (`learned_detection`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:
    from envs.segmenter.segmenter import Segmenter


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


def learned_detection(segmenter: "Segmenter", left_rgb: np.ndarray, right_rgb: np.ndarray, K: np.ndarray,
                      baseline: float, max_objects: int) -> dict[str, np.ndarray]:
    """The observation's detection entries from the segmenter's stereo slots: `instance_mask`,
    `instance_mask_right` (H, W) uint8, `category` (max_objects,) int64 (−1 empty) and
    `slot_score` (max_objects,) float64, the slot's confidence in [0, 1] (0 for empty slots)."""
    stereo = segmenter.segment_stereo(left_rgb, right_rgb, K, baseline, max_objects)
    score = np.zeros(max_objects, np.float64)
    score[:len(stereo.scores)] = np.clip(stereo.scores, 0.0, 1.0)
    return {"instance_mask": stereo.instance_mask, "instance_mask_right": stereo.instance_mask_right,
            "category": stereo.category.astype(np.int64), "slot_score": score}
