"""The segmenter on stereo scenes: per-view mask scoring, association outcomes, timings.

    result = evaluate(segmenter, scenes, CATEGORIES)      # the JSON-ready figures of the quality command
"""
from __future__ import annotations

import time
from typing import Iterable

import numpy as np

from envs.segmenter.instances import upsample_mask
from envs.segmenter.segmenter import Segmenter, StereoSegmentation
from perception.segmentation.scoring import ScoredView, association_outcomes, coco_mask_ap, glass_iou
from studies.segmentation.views import StereoScene, ViewTruth, min_pixels_for, view_truth


def scored(truth: ViewTruth, masks: np.ndarray, categories: np.ndarray, scores: np.ndarray) -> ScoredView:
    return ScoredView(truth.masks, truth.categories, truth.ignore, masks, categories, scores)


def ceiling_view(truth: ViewTruth, net_size: tuple[int, int]) -> ScoredView:
    """The truth itself downsampled to the network resolution (a mask is its pixels > half
    covered) and upsampled back as the segmenter upsamples: what the resolution alone costs."""
    import cv2

    h, w = truth.masks.shape[1:]
    small = [cv2.resize(m.astype(np.float32), net_size, interpolation=cv2.INTER_AREA) > 0.5 for m in truth.masks]
    masks = np.array([upsample_mask(m, (w, h)) for m in small], bool).reshape(len(small), h, w)
    return scored(truth, masks, truth.categories, np.ones(len(small)))


def scene_outcomes(scene: StereoScene, seg: StereoSegmentation, min_pixels: int) -> list[str]:
    """Association outcome of each object with >= min_pixels pixels in both views."""
    slots = [s for s in range(1, len(scene.category) + 1) if scene.category[s - 1] >= 0
             and (scene.left_mask == s).sum() >= min_pixels and (scene.right_mask == s).sum() >= min_pixels]
    gl = np.array([scene.left_mask == s for s in slots], bool).reshape(len(slots), *scene.left_mask.shape)
    gr = np.array([scene.right_mask == s for s in slots], bool).reshape(len(slots), *scene.right_mask.shape)
    return association_outcomes(gl, gr, seg.left.masks, seg.right.masks, seg.pairs)


def evaluate(segmenter: Segmenter, scenes: Iterable[StereoScene], categories: tuple[str, ...]) -> dict:
    """Mask AP over every view (left and right) and over left views, the resolution ceiling,
    glass IoU, association shares and ms per view (segment_stereo's wall time / 2, and the network's)."""
    views, left_views, ceiling, outcomes, seconds, network = [], [], [], [], [], []
    m = segmenter.config.model
    n_scenes = 0
    for scene in scenes:
        n_scenes += 1
        min_px = min_pixels_for(scene.left_mask.shape)
        start = time.perf_counter()
        seg = segmenter.segment_stereo(scene.left_rgb, scene.right_rgb, scene.K, scene.baseline)
        seconds.append(time.perf_counter() - start)
        start = time.perf_counter()
        segmenter.maps([scene.left_rgb, scene.right_rgb])
        network.append(time.perf_counter() - start)
        for mask, inst, is_left in ((scene.left_mask, seg.left, True), (scene.right_mask, seg.right, False)):
            truth = view_truth(mask, scene.category, min_px)
            view = scored(truth, inst.masks, inst.categories, inst.scores)
            views.append(view)
            if is_left:
                left_views.append(view)
            ceiling.append(ceiling_view(truth, (m.input_width, m.input_height)))
        outcomes += scene_outcomes(scene, seg, min_px)
    counts = {k: outcomes.count(k) for k in ("correct", "wrong", "missed")}
    return {"scenes": n_scenes, "views": len(views),
            "mask_ap": coco_mask_ap(views, categories), "mask_ap_left": coco_mask_ap(left_views, categories),
            "resolution_ceiling": {"input_size": [m.input_width, m.input_height],
                                   "mask_ap": coco_mask_ap(ceiling, categories)},
            "glass_iou": glass_iou(views),
            "association": {"objects": len(outcomes), **counts,
                            "share_correct": counts["correct"] / len(outcomes) if outcomes else float("nan")},
            "ms_per_view": {"segment": 1000 * float(np.median(seconds)) / 2, "network": 1000 * float(np.median(network)) / 2,
                            "segment_mean": 1000 * float(np.mean(seconds)) / 2} if seconds else {}}
