"""Average precision over records (docs/design.md §ap): VOC all-point AP, thresholds and curves.

Under the default protocol (`all`, `eval.score`) each record pairs one ground truth with at most
one prediction (the benchmark assigns them by slot), so matching is per record: at a threshold a
record with a prediction is a true positive if it has a ground truth and meets the threshold,
and a false positive otherwise (a spurious prediction, `gt` null, is always one). Recall divides
by the number of records with a ground truth, so misses (`pred` null) lower recall: every
ground truth counts, unlike the NOCS code, which drops pairs below IoU 0.1 before pose matching
(that rule is `eval.nocs_protocol`).

Ranking: predictions by score, descending; predictions with the same score form one block that
enters the precision-recall curve at once (precision and recall are taken only after a whole
block), so AP does not depend on the order of tied records.

Thresholds compare with a tolerance of `TOLERANCE` (`meets`, `within`, `exceeds`): an error of
exactly 5° is within 5° even when its floating-point value is 5.000000000001.
"""
from __future__ import annotations

import numpy as np

TOLERANCE = 1e-9
"""Absolute tolerance of every threshold comparison (degrees, cm, IoU)."""

IOU_THRESHOLDS = np.round(np.arange(0, 101) / 100, 2)
"""IoU curve thresholds 0–1 in steps of 0.01."""
DEGREE_THRESHOLDS = np.arange(0, 61, dtype=float)
"""Rotation curve thresholds 0–60° in 1° steps."""
CM_THRESHOLDS = np.arange(0, 21) / 2
"""Translation curve thresholds 0–10 cm in 0.5 cm steps."""

IOU_COLUMNS = {"3D25": ("iou3d", 0.25), "3D50": ("iou3d", 0.50), "3D75": ("iou3d", 0.75),
               "oIoU25": ("oiou", 0.25), "oIoU50": ("oiou", 0.50)}
"""AP column -> (IoU kind, threshold); a true positive has IoU ≥ threshold."""
POSE_COLUMNS = {"5deg2cm": (5, 2), "5deg5cm": (5, 5), "10deg2cm": (10, 2), "10deg5cm": (10, 5),
                "10deg10cm": (10, 10)}
"""AP column -> (degrees, cm); a true positive has rotation error ≤ degrees and translation ≤ cm."""


def meets(values, threshold):
    """values ≥ threshold, up to `TOLERANCE` (an IoU "at least" test); NaN gives False. Broadcasts."""
    return np.asarray(values, float) >= np.asarray(threshold, float) - TOLERANCE


def within(values, threshold):
    """values ≤ threshold, up to `TOLERANCE` (an error "at most" test); NaN gives False. Broadcasts."""
    return np.asarray(values, float) <= np.asarray(threshold, float) + TOLERANCE


def exceeds(values, threshold):
    """values > threshold by more than `TOLERANCE` (the NOCS code's strict IoU test); NaN gives
    False. Broadcasts."""
    return np.asarray(values, float) > np.asarray(threshold, float) + TOLERANCE


def average_precision(scores, tp, n_gt: int):
    """VOC all-point AP (a fraction) of ranked predictions, tied scores as one block.

    `scores` (N,): one per prediction, any order; `tp`: (N,) booleans, or (T, N) with one row per
    threshold; `n_gt`: the number of ground truths, misses included. The curve has one point
    per distinct score: precision and recall of all predictions scoring at least that much.
    Precision is made monotone (running max from the right) and AP = Σ Δrecall · precision.
    Permuting `scores` and the columns of `tp` alike leaves AP unchanged. Returns a float for
    1-d `tp`, a (T,) array for 2-d; NaN where `n_gt` is 0 (AP is undefined without ground
    truth)."""
    tp = np.asarray(tp, bool)
    rows = np.atleast_2d(tp)
    scores = np.asarray(scores, float).reshape(-1)
    if rows.shape[1] != len(scores):
        raise ValueError(f"tp has {rows.shape[1]} columns for {len(scores)} scores")
    if n_gt <= 0:
        out = np.full(len(rows), np.nan)
    elif len(scores) == 0:
        out = np.zeros(len(rows))
    else:
        if np.sum(rows, axis=1).max() > n_gt:
            raise ValueError(f"more true positives than the {n_gt} ground truths")
        order = np.argsort(-scores, kind="stable")
        ranked = scores[order]
        block_end = np.flatnonzero(np.r_[ranked[1:] != ranked[:-1], True])  # last rank of each block
        ctp = np.cumsum(rows[:, order], axis=1)[:, block_end]
        precision = ctp / (block_end + 1)
        envelope = np.maximum.accumulate(precision[:, ::-1], axis=1)[:, ::-1]
        gained = np.diff(ctp, axis=1, prepend=0)  # true positives entering with each block
        out = np.sum(gained * envelope, axis=1) / n_gt  # Δrecall = gained / n_gt; exact for AP = 1
    return float(out[0]) if tp.ndim == 1 else out


def mean_ap(per_category) -> float:
    """mAP: the unweighted mean of the categories' APs (a mapping or sequence), ignoring undefined
    (NaN) ones; NaN if none is defined."""
    values = list(per_category.values()) if hasattr(per_category, "values") else list(per_category)
    values = [v for v in values if np.isfinite(v)]
    return float(np.mean(values)) if values else float("nan")
