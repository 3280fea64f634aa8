"""Left-right association of one stereo pair's instances into slots (rectified views, right
camera `baseline` to the right: an object at depth z appears d = fx * baseline / z pixels further
left in the right view).

    pairs = associate(left, right, fx=300.0, baseline=0.12, config=InstanceConfig())   # [(i_left, j_right), ...]

A pair's score is the best IoU of the left mask shifted left by d against the right mask over
the disparities of depths [min_depth, max_depth], times the agreement of their category
probabilities; the pairing maximises the total score (Hungarian), and pairs under
`min_pair_score` are dropped.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from envs.segmenter.config import InstanceConfig
from envs.segmenter.instances import ViewInstances


def disparity_range(fx: float, baseline: float, config: InstanceConfig) -> tuple[int, int]:
    """(lowest, highest) integer disparity in pixels of depths [max_depth, min_depth]."""
    return int(np.floor(fx * baseline / config.max_depth)), int(np.ceil(fx * baseline / config.min_depth))


def shifted_iou(left: np.ndarray, right: np.ndarray, d_range: tuple[int, int]) -> tuple[float, int]:
    """(best IoU, its disparity d) of left[y, x] against right[y, x - d] over d in d_range (both
    (h, w) bool): row-wise cross-correlation by FFT."""
    h, w = left.shape
    lo, hi = max(0, d_range[0]), min(w - 1, d_range[1])
    rows = left.any(1) & right.any(1)
    if lo > hi or not rows.any():
        return 0.0, 0
    L, R = left[rows].astype(np.float32), right[rows].astype(np.float32)
    n = 2 * w
    corr = np.fft.irfft(np.fft.rfft(L, n) * np.conj(np.fft.rfft(R, n)), n).sum(0)
    inter = np.clip(np.rint(corr[lo:hi + 1]), 0, None)
    # pixels of the left mask that shift outside the view cannot overlap but still count in the union
    union = left.sum() + right.sum() - inter
    iou = inter / np.maximum(union, 1)
    k = int(np.argmax(iou))
    return float(iou[k]), lo + k


def pair_scores(left: ViewInstances, right: ViewInstances, fx: float, baseline: float,
                config: InstanceConfig) -> np.ndarray:
    """(N_left, N_right) scores at the network resolution (fx there)."""
    d_range = disparity_range(fx, baseline, config)
    scores = np.zeros((len(left), len(right)))
    for i in range(len(left)):
        li = left.labels == i + 1
        for j in range(len(right)):
            iou, _ = shifted_iou(li, right.labels == j + 1, d_range)
            scores[i, j] = iou * float(np.dot(left.category_probs[i], right.category_probs[j])) ** 0.5
    return scores


def associate(left: ViewInstances, right: ViewInstances, fx: float, baseline: float,
              config: InstanceConfig) -> list[tuple[int, int]]:
    """[(left index, right index), ...] ordered by left index; `fx` at the network resolution
    (the resolution of the instances' `labels`)."""
    if not len(left) or not len(right):
        return []
    scores = pair_scores(left, right, fx, baseline, config)
    rows, cols = linear_sum_assignment(-scores)
    return sorted((int(i), int(j)) for i, j in zip(rows, cols) if scores[i, j] >= config.min_pair_score)
