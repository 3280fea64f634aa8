"""Instances of one view from the segmenter's per-pixel maps: glass minus boundary gives cores
(connected components), every glass pixel joins its nearest core.

    view = extract_instances(class_prob, boundary_prob, InstanceConfig(), out_size=(640, 480))
    view.masks          # (N, H, W) bool at out_size; view.categories (N,) ids; view.scores (N,) in [0, 1]
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import distance_transform_edt

from envs.segmenter.config import InstanceConfig


@dataclass
class ViewInstances:
    """The instances of one view, largest first."""

    masks: np.ndarray
    """(N, H, W) bool at the view's resolution."""
    categories: np.ndarray
    """(N,) int64 category ids (`assets.CATEGORIES` order)."""
    scores: np.ndarray
    """(N,) float64 confidence in [0, 1]: mean glass probability x mean probability of the category."""
    category_probs: np.ndarray
    """(N, categories) float64 mean category probabilities over each instance (rows sum to 1)."""
    labels: np.ndarray
    """(h, w) int32 instance map at the network resolution (0 none, k + 1 = instance k)."""

    def __len__(self) -> int:
        return len(self.categories)


def instance_labels(glass: np.ndarray, boundary: np.ndarray, config: InstanceConfig) -> np.ndarray:
    """(h, w) int32 labels (0 none, 1..N): 4-connected cores of glass & ~boundary with at least
    `min_core_px` pixels, grown over the remaining glass pixels by nearest core."""
    core = (glass & ~boundary).astype(np.uint8)
    n, comp, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=4)
    keep = [k for k in range(1, n) if stats[k, cv2.CC_STAT_AREA] >= config.min_core_px]
    lut = np.zeros(n, np.int32)
    lut[keep] = np.arange(1, len(keep) + 1)
    cores = lut[comp]
    if not keep:
        return cores
    _, (iy, ix) = distance_transform_edt(cores == 0, return_indices=True)
    grown = cores[iy, ix]
    grown[~glass] = 0
    return grown


def upsample_mask(mask: np.ndarray, out_size: tuple[int, int]) -> np.ndarray:
    """(h, w) bool -> (H, W) bool for out_size = (W, H): bilinear resize of the mask, > 0.5."""
    if mask.shape[::-1] == tuple(out_size):
        return mask.copy()
    return cv2.resize(mask.astype(np.float32), tuple(out_size), interpolation=cv2.INTER_LINEAR) > 0.5


def extract_instances(class_prob: np.ndarray, boundary_prob: np.ndarray, config: InstanceConfig,
                      out_size: tuple[int, int]) -> ViewInstances:
    """class_prob (C, h, w) softmax (background first), boundary_prob (h, w) -> the view's instances
    with masks at out_size = (W, H); instances under `min_instance_px` network pixels are dropped."""
    glass = (1.0 - class_prob[0]) > config.fg_threshold
    labels = instance_labels(glass, boundary_prob > config.boundary_threshold, config)
    masks, cats, scores, probs = [], [], [], []
    final = np.zeros_like(labels)
    order = np.argsort(-np.bincount(labels.ravel())[1:], kind="stable") + 1 if labels.max() > 0 else []
    for k in order:
        region = labels == k
        if region.sum() < config.min_instance_px:
            continue
        p = class_prob[1:, region].mean(axis=1)
        p = p / max(p.sum(), 1e-12)
        c = int(np.argmax(p))
        final[region] = len(cats) + 1
        masks.append(upsample_mask(region, out_size))
        cats.append(c)
        scores.append(float((1.0 - class_prob[0][region]).mean() * p[c]))
        probs.append(p)
    w, h = out_size
    n_cat = class_prob.shape[0] - 1
    return ViewInstances(masks=np.array(masks, bool).reshape(len(masks), h, w), categories=np.array(cats, np.int64),
                         scores=np.array(scores, np.float64), category_probs=np.array(probs, np.float64).reshape(-1, n_cat),
                         labels=final)
