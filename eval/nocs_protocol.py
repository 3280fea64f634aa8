"""The NOCS evaluation code's matching rule: `python -m eval.score RECORDS --protocol nocs`.

What `compute_degree_cm_mAP` of the NOCS code (hughw19/NOCS_CVPR2019 `utils.py`; SPD, SGPA and
StereoPose evaluate with it) does with `use_matches_for_pose=True`, `iou_pose_thres=0.1`, per
estimator and category:

1. IoU matching, per image (our `scene`) and IoU threshold: predictions in descending score each
   take the unmatched ground truth of the image with the highest IoU, if that IoU is above the
   threshold (strictly). Any object of the image qualifies, not only the record's own one. IoU
   AP: matched predictions are true positives; recall is over every ground truth.
2. Pose filter: only the ground truths and predictions matched at 3D IoU > 0.1 stay; a wild
   prediction and the object it missed both leave the pose columns.
3. Pose matching among the survivors, per image and (degrees, cm) threshold: predictions in
   descending score each take the unmatched ground truth with the smallest degrees + cm sum
   among those within both thresholds (≤). Pose AP: recall over the surviving ground truths.

Curves as in that code: the rotation curve allows up to 100 cm, the translation curve any angle.

Where this differs from that code, on purpose (docs/design.md §protocols): tied scores are one block, where the
code's `argsort` leaves ties in arbitrary order. In matching, the pairs of tied predictions are
taken best first (highest IoU, smallest error), remaining ties by a key of the records' content;
in AP, tied predictions enter the curve together (`eval.ap`). So nothing depends on record order.
Comparisons use `eval.ap`'s 1e-9 tolerance. The `3D` IoU is the per-axis one (`eval.iou`); oIoU
columns use the same matching with the exact oriented IoU. Mean errors, counts, grasp and latency
columns do not depend on the protocol.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eval.ap import (CM_THRESHOLDS, DEGREE_THRESHOLDS, IOU_COLUMNS, IOU_THRESHOLDS, POSE_COLUMNS,
                     average_precision, exceeds, within)

POSE_IOU_THRESHOLD = 0.1
"""The NOCS code's `iou_pose_thres`: pose columns keep pairs matched above this 3D IoU."""
CURVE_MAX_CM = 100.0
"""Translation allowed on the rotation curve (the NOCS code's appended 100 cm threshold)."""


@dataclass
class PairTable:
    """Every (ground truth, prediction) pair of records with the same (estimator, category, scene).

    All arrays are (P,); `gt` and `pred` index the records."""

    gt: np.ndarray
    pred: np.ndarray
    iou3d: np.ndarray
    oiou: np.ndarray
    rot_err: np.ndarray
    """degrees"""
    trans_err: np.ndarray
    """cm"""


def group_pairs(group: np.ndarray, has_gt: np.ndarray, has_pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gt record indices, pred record indices) of every ground truth × prediction pair within
    each group of equal `group` keys (N,), in record order."""
    gts, preds = [np.zeros(0, int)], [np.zeros(0, int)]
    _, inverse = np.unique(group, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    for members in np.split(order, np.flatnonzero(np.diff(inverse[order])) + 1):
        a, b = members[has_gt[members]], members[has_pred[members]]
        gts.append(np.repeat(a, len(b)))
        preds.append(np.tile(b, len(a)))
    return np.concatenate(gts), np.concatenate(preds)


def greedy_match(pred: np.ndarray, gt: np.ndarray, score: np.ndarray, cost: np.ndarray,
                 tiebreak: np.ndarray, eligible: np.ndarray) -> np.ndarray:
    """One-to-one greedy matching of pairs, separately per threshold.

    `pred`, `gt` (P,): the pair's prediction and ground-truth ids; `score` (P,): its prediction's
    score; `cost` (P,): lower is a better pair; `tiebreak` (P,): an order-free key for exact ties;
    `eligible` (T, P): whether the pair may match at each threshold. Pairs are taken in order of
    descending score, then ascending cost, then tiebreak; a pair matches when it is eligible and
    neither its prediction nor its ground truth has matched yet. With distinct scores that is
    the NOCS loop: each prediction in turn takes its best eligible unmatched ground truth.
    Returns (T, P) booleans: the pairs that matched."""
    eligible = np.atleast_2d(np.asarray(eligible, bool))
    rank = np.empty(len(pred), int)
    rank[np.lexsort((tiebreak, cost, -np.asarray(score, float)))] = np.arange(len(pred))
    _, p_id = np.unique(pred, return_inverse=True)
    _, g_id = np.unique(gt, return_inverse=True)
    matched = eligible.copy()  # an eligible pair sharing neither end with another eligible pair matches
    for t in range(len(eligible)):
        candidates = np.flatnonzero(eligible[t])
        shared = (np.bincount(p_id[candidates])[p_id[candidates]] > 1) | (np.bincount(g_id[candidates])[g_id[candidates]] > 1)
        contested = candidates[shared]
        if not len(contested):
            continue
        matched[t, contested] = False
        used_pred, used_gt = set(), set()
        for k in contested[np.argsort(rank[contested])]:  # only contested pairs compete with each other
            if p_id[k] not in used_pred and g_id[k] not in used_gt:
                used_pred.add(p_id[k])
                used_gt.add(g_id[k])
                matched[t, k] = True
    return matched


def _ap_of_matches(pairs: PairTable, keep: np.ndarray, preds: np.ndarray, gts: np.ndarray,
                   scores: np.ndarray, cost: np.ndarray, tiebreak: np.ndarray, eligible: np.ndarray) -> np.ndarray:
    """(T,) AP fractions: greedy matching over the pairs `keep` (P,), the predictions `preds`
    ranked by `scores` (record-indexed), recall over the ground truths `gts`."""
    k = np.flatnonzero(keep)
    matched = greedy_match(pairs.pred[k], pairs.gt[k], scores[pairs.pred[k]], cost[k], tiebreak[k], eligible[:, k])
    position = np.full(len(scores), -1)
    position[preds] = np.arange(len(preds))
    tp = np.zeros((len(eligible), len(preds)), bool)
    hit_t, hit_k = np.nonzero(matched)
    tp[hit_t, position[pairs.pred[k][hit_k]]] = True
    return average_precision(scores[preds], tp, len(gts))


def nocs_category_aps(pairs: PairTable, scores: np.ndarray, sel_gt: np.ndarray, sel_pred: np.ndarray,
                      record_key: np.ndarray, use_matches_for_pose: bool = True) -> tuple[dict, dict]:
    """(AP fractions per column, AP curves) of one estimator and category under the NOCS rule.

    `scores` (N,): prediction scores by record; `sel_gt`, `sel_pred` (N,): the estimator's and
    category's records with a ground truth / a prediction; `record_key` (N,) ints: an order-free
    rank of each record's content (ties between otherwise equal pairs). `use_matches_for_pose`
    False skips the IoU > 0.1 filter (the NOCS code's other mode: pose matching over all pairs).
    Columns and curve kinds as `eval.score.category_aps`; NaN without ground truth; pose APs are 0
    where ground truth exists but none survives the IoU filter (so the NOCS code computes it)."""
    gts, preds = np.flatnonzero(sel_gt), np.flatnonzero(sel_pred)
    in_cat = sel_gt[pairs.gt] & sel_pred[pairs.pred]
    tiebreak = record_key[pairs.pred] * (len(record_key) + 1) + record_key[pairs.gt]
    aps, curves = {}, {}

    def iou_ap(kind: str, thresholds: np.ndarray) -> np.ndarray:
        iou = getattr(pairs, kind)
        return _ap_of_matches(pairs, in_cat, preds, gts, scores, -iou, tiebreak,
                              exceeds(iou[None], np.asarray(thresholds)[:, None]))

    for col, (kind, thr) in IOU_COLUMNS.items():
        aps[col] = float(iou_ap(kind, [thr])[0])
    curves["iou3d"], curves["oiou"] = iou_ap("iou3d", IOU_THRESHOLDS), iou_ap("oiou", IOU_THRESHOLDS)

    keep, pose_preds, pose_gts = in_cat, preds, gts
    if use_matches_for_pose:
        k = np.flatnonzero(in_cat)
        hit = greedy_match(pairs.pred[k], pairs.gt[k], scores[pairs.pred[k]], -pairs.iou3d[k], tiebreak[k],
                           exceeds(pairs.iou3d[k], POSE_IOU_THRESHOLD)[None])[0]
        pose_preds = np.intersect1d(preds, pairs.pred[k][hit])
        pose_gts = np.intersect1d(gts, pairs.gt[k][hit])
        keep = in_cat & np.isin(pairs.pred, pose_preds) & np.isin(pairs.gt, pose_gts)
    empty = len(gts) > 0 and len(pose_gts) == 0  # nothing survives the filter: the NOCS code gives 0
    rot, trans = pairs.rot_err, pairs.trans_err
    cost = rot + trans  # the NOCS code ranks candidate ground truths by degrees + cm

    def pose_ap(degrees, cm) -> np.ndarray:
        eligible = within(rot[None], np.asarray(degrees, float)[:, None]) & within(trans[None], np.asarray(cm, float)[:, None])
        if empty:
            return np.zeros(len(eligible))
        return _ap_of_matches(pairs, keep, pose_preds, pose_gts, scores, cost, tiebreak, eligible)

    pose_cols = list(POSE_COLUMNS.items())
    values = pose_ap([d for _, (d, _) in pose_cols], [c for _, (_, c) in pose_cols])
    aps.update({col: float(v) for (col, _), v in zip(pose_cols, values)})
    curves["rotation"] = pose_ap(DEGREE_THRESHOLDS, np.full(len(DEGREE_THRESHOLDS), CURVE_MAX_CM))
    curves["translation"] = pose_ap(np.full(len(CM_THRESHOLDS), 360.0), CM_THRESHOLDS)
    return aps, curves
