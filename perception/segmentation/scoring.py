"""Mask quality of instance predictions against ground truth: COCO mask AP (pycocotools),
glass-vs-background IoU and left-right association.

    view = ScoredView(gt_masks, gt_categories, gt_ignore, pred_masks, pred_categories, pred_scores)
    ap = coco_mask_ap([view, ...], CATEGORIES)     # {"all": {...}, "bottle": {"AP", "AP50", "AP75", "objects"}, ...}
    iou = glass_iou([view, ...])

AP figures are percent, COCO's definition (IoU thresholds 0.50:0.05:0.95, 101 recall points,
up to 100 detections per view); "all" is the mean over the categories that have objects.
Ground truth flagged `ignore` (e.g. objects too small to evaluate) is a COCO crowd region:
detections on it are neither true nor false positives.
"""
from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval


@dataclass
class ScoredView:
    """One view's truth and predictions, masks (N, H, W) bool at one resolution."""

    gt_masks: np.ndarray
    gt_categories: np.ndarray
    gt_ignore: np.ndarray
    """(N_gt,) bool: not evaluated (crowd region)."""
    pred_masks: np.ndarray
    pred_categories: np.ndarray
    pred_scores: np.ndarray


def encode(mask: np.ndarray) -> dict:
    """COCO RLE of one (H, W) bool mask."""
    return mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))


def coco_datasets(views: list[ScoredView], categories: tuple[str, ...]) -> tuple[COCO, list[dict]]:
    """(ground-truth COCO index, detection results) of `views` (image ids 1.., category ids 1 + id)."""
    images, annotations, results = [], [], []
    for image_id, v in enumerate(views, start=1):
        h, w = v.gt_masks.shape[1:] if len(v.gt_masks) else v.pred_masks.shape[1:]
        images.append({"id": image_id, "height": int(h), "width": int(w)})
        for m, c, ignore in zip(v.gt_masks, v.gt_categories, v.gt_ignore):
            rle = encode(m)
            annotations.append({"id": len(annotations) + 1, "image_id": image_id, "category_id": int(c) + 1,
                                "segmentation": rle, "area": float(mask_utils.area(rle)),
                                "bbox": mask_utils.toBbox(rle).tolist(), "iscrowd": int(bool(ignore))})
        for m, c, s in zip(v.pred_masks, v.pred_categories, v.pred_scores):
            results.append({"image_id": image_id, "category_id": int(c) + 1, "segmentation": encode(m), "score": float(s)})
    gt = COCO()
    gt.dataset = {"images": images, "annotations": annotations,
                  "categories": [{"id": k + 1, "name": n} for k, n in enumerate(categories)]}
    with contextlib.redirect_stdout(io.StringIO()):
        gt.createIndex()
    return gt, results


def _mean_valid(p: np.ndarray) -> float:
    valid = p[p > -1]
    return float(100.0 * valid.mean()) if valid.size else float("nan")


def coco_mask_ap(views: list[ScoredView], categories: tuple[str, ...]) -> dict:
    """{"all" and each category: {"AP", "AP50", "AP75", "objects"}} (percent; NaN without objects)."""
    gt, results = coco_datasets(views, categories)
    counts = {n: sum(int(((v.gt_categories == k) & ~v.gt_ignore).sum()) for v in views) for k, n in enumerate(categories)}
    out: dict = {}
    if not results or not any(counts.values()):
        zero = {"AP": 0.0, "AP50": 0.0, "AP75": 0.0}
        return {"all": {**zero, "objects": sum(counts.values())},
                **{n: ({**zero} if counts[n] else {"AP": float("nan"), "AP50": float("nan"), "AP75": float("nan")})
                   | {"objects": counts[n]} for n in categories}}
    with contextlib.redirect_stdout(io.StringIO()):
        dt = gt.loadRes(results)
        ev = COCOeval(gt, dt, "segm")
        ev.evaluate()
        ev.accumulate()
    precision = ev.eval["precision"]  # [T, R, K, A, M]; area 'all' = 0, maxDets 100 = last
    thresholds = list(np.round(ev.params.iouThrs, 2))
    t50, t75 = thresholds.index(0.5), thresholds.index(0.75)
    for k, name in enumerate(categories):
        p = precision[:, :, k, 0, -1]
        out[name] = {"AP": _mean_valid(p), "AP50": _mean_valid(p[t50]), "AP75": _mean_valid(p[t75]),
                     "objects": counts[name]}
    present = [n for n in categories if counts[n]]
    out["all"] = {key: float(np.mean([out[n][key] for n in present])) for key in ("AP", "AP50", "AP75")}
    out["all"]["objects"] = sum(counts.values())
    return out


def glass_iou(views: list[ScoredView]) -> float:
    """Pooled IoU of predicted glass (any predicted instance) against true glass (any object,
    ignored ones included) over every pixel of every view."""
    inter = union = 0
    for v in views:
        shape = v.gt_masks.shape[1:] if len(v.gt_masks) else v.pred_masks.shape[1:]
        true = v.gt_masks.any(0) if len(v.gt_masks) else np.zeros(shape, bool)
        pred = v.pred_masks.any(0) if len(v.pred_masks) else np.zeros(shape, bool)
        inter += int((true & pred).sum())
        union += int((true | pred).sum())
    return inter / union if union else 1.0


def mask_ious(gt: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """(N_gt, N_pred) IoU of (N, H, W) bool masks."""
    if not len(gt) or not len(pred):
        return np.zeros((len(gt), len(pred)))
    g = gt.reshape(len(gt), -1).astype(np.float32)
    p = pred.reshape(len(pred), -1).astype(np.float32)
    inter = g @ p.T
    union = g.sum(1)[:, None] + p.sum(1)[None, :] - inter
    return inter / np.maximum(union, 1)


def matched(gt: np.ndarray, pred: np.ndarray, threshold: float = 0.5) -> list[int | None]:
    """For each ground-truth mask, the prediction with IoU >= threshold (the best), else None."""
    ious = mask_ious(gt, pred)
    return [int(np.argmax(row)) if len(row) and row.max() >= threshold else None for row in ious]


def association_outcomes(gt_left: np.ndarray, gt_right: np.ndarray, pred_left: np.ndarray, pred_right: np.ndarray,
                         pairs: list[tuple[int, int]]) -> list[str]:
    """Per object (its masks gt_left[k], gt_right[k]): "correct" when its left and right matches
    (IoU >= 0.5) form one associated pair, "missed" when a view has no match, "wrong" otherwise."""
    left, right = matched(gt_left, pred_left), matched(gt_right, pred_right)
    out = []
    for i, j in zip(left, right):
        if i is None or j is None:
            out.append("missed")
        else:
            out.append("correct" if (i, j) in pairs else "wrong")
    return out
