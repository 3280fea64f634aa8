"""Detections matched to ground-truth objects by mask IoU >= 0.5, one to one."""
import numpy as np
import pytest

from eval.mask_matching import MATCH_IOU, mask_ious, match_detections


def box(mask: np.ndarray, slot: int, rows: slice, cols: slice) -> np.ndarray:
    mask[rows, cols] = slot
    return mask


def test_iou_of_box_masks_is_exact():
    gt = box(np.zeros((20, 40), np.uint8), 3, slice(0, 10), slice(0, 10))      # 100 px
    det = box(np.zeros((20, 40), np.uint8), 5, slice(0, 10), slice(4, 14))     # 100 px, 60 shared
    gt_slots, det_slots, iou = mask_ious(gt, det)
    assert list(gt_slots) == [3] and list(det_slots) == [5]
    assert iou[0, 0] == pytest.approx(60 / 140)


def test_match_at_iou_0_6_none_at_0_4_a_false_positive_and_a_miss():
    gt = np.zeros((40, 100), np.uint8)
    det = np.zeros((40, 100), np.uint8)
    box(gt, 1, slice(0, 10), slice(0, 16))      # 160 px
    box(det, 1, slice(0, 10), slice(4, 16))     # 120 px inside object 1 ...
    box(det, 1, slice(20, 24), slice(0, 10))    # ... and 40 outside: 120 / 200 = 0.6
    box(gt, 2, slice(0, 10), slice(40, 54))     # 140 px
    box(det, 2, slice(0, 10), slice(46, 60))    # 140 px, 80 shared: 80 / 200 = 0.4
    box(gt, 3, slice(25, 35), slice(70, 80))    # never detected: a miss
    box(det, 4, slice(30, 38), slice(20, 30))   # on no object: a false positive
    gt_slots, det_slots, iou = mask_ious(gt, det)
    table = {(int(g), int(d)): iou[i, j] for i, g in enumerate(gt_slots) for j, d in enumerate(det_slots)}
    assert table[1, 1] == pytest.approx(0.6) and table[2, 2] == pytest.approx(0.4)
    assert table[3, 4] == 0 and table[1, 4] == 0
    matches = match_detections(gt, det)
    assert set(matches) == {1} and matches[1].gt_slot == 1 and matches[1].iou == pytest.approx(0.6)
    assert {m.gt_slot for m in matches.values()} == {1}   # objects 2 and 3 missed, detections 2 and 4 unmatched


def test_iou_0_4_does_not_match_and_the_threshold_is_inclusive():
    gt = box(np.zeros((10, 40), np.uint8), 1, slice(0, 10), slice(0, 14))   # 140 px
    det = box(np.zeros((10, 40), np.uint8), 2, slice(0, 10), slice(6, 20))  # 140 px, 80 shared: 80 / 200
    assert mask_ious(gt, det)[2][0, 0] == pytest.approx(0.4)
    assert match_detections(gt, det) == {}
    assert match_detections(gt, det, threshold=0.4)[2].gt_slot == 1


def test_each_object_goes_to_its_best_detection_only():
    gt = box(np.zeros((10, 40), np.uint8), 1, slice(0, 10), slice(0, 20))        # 200 px
    det = box(np.zeros((10, 40), np.uint8), 1, slice(0, 10), slice(0, 18))       # IoU 0.9
    det = box(det, 2, slice(0, 10), slice(18, 40))                               # IoU 20 / 400
    matches = match_detections(gt, det, threshold=0.01)
    assert set(matches) == {1} and matches[1].iou == pytest.approx(0.9)


def test_masks_of_other_shapes_are_refused():
    with pytest.raises(ValueError, match="differ in shape"):
        match_detections(np.zeros((4, 4), np.uint8), np.zeros((4, 5), np.uint8))
