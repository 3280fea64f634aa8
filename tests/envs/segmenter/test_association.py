"""Left-right association by shifted-mask IoU within the disparity range."""
import numpy as np

from envs.segmenter.association import associate, disparity_range, shifted_iou
from envs.segmenter.config import InstanceConfig
from envs.segmenter.instances import ViewInstances


def view(boxes: list[tuple[int, int, int, int]], categories: list[int], shape=(60, 160)) -> ViewInstances:
    labels = np.zeros(shape, np.int32)
    for k, (y0, y1, x0, x1) in enumerate(boxes):
        labels[y0:y1, x0:x1] = k + 1
    probs = np.eye(3)[categories] * 0.9 + 0.1 / 3
    return ViewInstances(masks=np.array([labels == k + 1 for k in range(len(boxes))]), categories=np.array(categories),
                         scores=np.ones(len(boxes)), category_probs=probs / probs.sum(1, keepdims=True), labels=labels)


def test_shifted_iou_finds_the_disparity():
    left = np.zeros((20, 100), bool)
    left[5:15, 60:70] = True
    right = np.roll(left, -23, axis=1)
    iou, d = shifted_iou(left, right, (10, 40))
    assert d == 23 and iou == 1.0
    assert shifted_iou(left, right, (30, 40))[0] < 0.5      # the true shift is outside the range
    assert shifted_iou(left, np.zeros_like(left), (10, 40)) == (0.0, 0)


def test_disparity_range_brackets_the_depths():
    lo, hi = disparity_range(300.0, 0.12, InstanceConfig(min_depth=0.2, max_depth=1.5))
    assert lo == 24 and hi == 180


def test_pairs_follow_shape_rows_and_disparity_not_index_order():
    cfg = InstanceConfig(min_depth=0.2, max_depth=1.5)   # disparities 24..180 px at fx 300
    left = view([(10, 50, 100, 115), (20, 40, 120, 150)], [0, 2])
    right = view([(20, 40, 80, 110), (10, 50, 60, 75)], [2, 0])   # shifted 40 px, listed in the other order
    assert associate(left, right, 300.0, 0.12, cfg) == [(0, 1), (1, 0)]


def test_implausible_pairs_stay_unassociated():
    cfg = InstanceConfig(min_depth=0.2, max_depth=1.5)
    left = view([(10, 50, 100, 115)], [0])
    shifted_right_of_left = view([(10, 50, 130, 145)], [0])      # negative disparity: not the same object
    assert associate(left, shifted_right_of_left, 300.0, 0.12, cfg) == []
    other_rows = view([(0, 8, 60, 75)], [0])
    assert associate(left, other_rows, 300.0, 0.12, cfg) == []
    assert associate(left, view([], []), 300.0, 0.12, cfg) == []
