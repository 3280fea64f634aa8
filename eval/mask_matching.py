"""Matching a detector's instance masks to the ground-truth objects by mask IoU: what the benchmark
does when estimators see learned masks instead of the renderer's (docs/benchmark.md §masks).

    matches = match_detections(gt_mask, detected_mask)     # {detected slot: Match(gt slot, iou)}

Both masks are (H, W) uint8 label maps of one view (0 none, i = slot i). Pairs are taken one to one,
highest IoU first, while IoU >= `MATCH_IOU`; a detected slot left unmatched is a false positive,
a ground-truth slot left unmatched is a miss.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MATCH_IOU = 0.5
"""A detection is its ground-truth object's when their masks' IoU is at least this (COCO's AP50 rule)."""


@dataclass(frozen=True)
class Match:
    """The ground-truth object a detected slot was matched to."""

    gt_slot: int
    iou: float


def mask_ious(gt_mask: np.ndarray, detected_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gt slots (G,), detected slots (D,), IoU (G, D)) of every occupied slot pair, by one joint
    histogram of the two label maps (both (H, W) uint8)."""
    if gt_mask.shape != detected_mask.shape:
        raise ValueError(f"masks differ in shape: {gt_mask.shape} vs {detected_mask.shape}")
    joint = np.bincount(gt_mask.astype(np.int64).ravel() * 256 + detected_mask.astype(np.int64).ravel(),
                        minlength=256 * 256).reshape(256, 256)
    gt_area, det_area = joint.sum(1), joint.sum(0)
    gt_slots, det_slots = np.flatnonzero(gt_area[1:]) + 1, np.flatnonzero(det_area[1:]) + 1
    inter = joint[np.ix_(gt_slots, det_slots)]
    union = gt_area[gt_slots, None] + det_area[None, det_slots] - inter
    return gt_slots, det_slots, inter / np.maximum(union, 1)


def match_detections(gt_mask: np.ndarray, detected_mask: np.ndarray,
                     threshold: float = MATCH_IOU) -> dict[int, Match]:
    """{detected slot: Match} one to one, greedily by descending IoU (ties: lower slots first),
    keeping pairs with IoU >= threshold."""
    gt_slots, det_slots, iou = mask_ious(gt_mask, detected_mask)
    order = sorted(((-iou[g, d], g, d) for g in range(len(gt_slots)) for d in range(len(det_slots))
                    if iou[g, d] >= threshold))
    matches: dict[int, Match] = {}
    taken: set[int] = set()
    for neg_iou, g, d in order:
        if int(det_slots[d]) in matches or g in taken:
            continue
        matches[int(det_slots[d])] = Match(int(gt_slots[g]), float(-neg_iou))
        taken.add(g)
    return matches
