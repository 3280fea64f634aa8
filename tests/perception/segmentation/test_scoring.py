"""COCO mask AP, glass IoU and association outcomes."""
import numpy as np
from pytest import approx

from perception.segmentation.scoring import ScoredView, association_outcomes, coco_mask_ap, glass_iou, matched

CATS = ("bottle", "cup", "mug")


def boxes(*spec) -> np.ndarray:
    out = np.zeros((len(spec), 40, 60), bool)
    for k, (y0, y1, x0, x1) in enumerate(spec):
        out[k, y0:y1, x0:x1] = True
    return out


GT = boxes((2, 20, 2, 20), (22, 38, 30, 58))


def test_perfect_predictions_score_100_and_missing_categories_are_nan():
    v = ScoredView(GT, np.array([0, 1]), np.zeros(2, bool), GT.copy(), np.array([0, 1]), np.array([0.9, 0.8]))
    ap = coco_mask_ap([v], CATS)
    assert ap["bottle"]["AP"] == approx(100.0) and ap["cup"]["AP50"] == approx(100.0) and ap["all"]["AP"] == approx(100.0)
    assert np.isnan(ap["mug"]["AP"]) and ap["mug"]["objects"] == 0 and ap["all"]["objects"] == 2


def test_wrong_category_and_false_positives_cost_ap():
    wrong = ScoredView(GT, np.array([0, 1]), np.zeros(2, bool), GT.copy(), np.array([0, 2]), np.array([0.9, 0.8]))
    ap = coco_mask_ap([wrong], CATS)
    assert ap["bottle"]["AP"] == approx(100.0) and ap["cup"]["AP"] == 0.0
    fp = boxes((2, 20, 2, 20), (22, 38, 30, 58), (25, 35, 2, 12))
    v = ScoredView(GT, np.array([0, 0]), np.zeros(2, bool), fp, np.array([0, 0, 0]), np.array([0.5, 0.4, 0.9]))
    assert coco_mask_ap([v], CATS)["bottle"]["AP50"] < 90.0


def test_loose_masks_pass_ap50_but_not_ap75():
    loose = boxes((2, 20, 2, 26))   # IoU 18/24 = 0.75 - a little: between 0.5 and 0.75
    loose[0, 2:20, 26:27] = True
    v = ScoredView(GT[:1], np.array([1]), np.zeros(1, bool), loose, np.array([1]), np.array([0.9]))
    ap = coco_mask_ap([v], CATS)
    assert ap["cup"]["AP50"] == approx(100.0) and ap["cup"]["AP75"] == 0.0


def test_ignored_objects_neither_count_nor_penalise():
    v = ScoredView(GT, np.array([0, 0]), np.array([False, True]), GT.copy(), np.array([0, 0]), np.array([0.9, 0.95]))
    ap = coco_mask_ap([v], CATS)
    assert ap["bottle"]["AP"] == approx(100.0) and ap["bottle"]["objects"] == 1


def test_glass_iou_pools_pixels():
    half = GT.copy()
    half[0, :, 11:] = False
    v = ScoredView(GT[:1], np.array([0]), np.zeros(1, bool), half[:1], np.array([0]), np.array([1.0]))
    assert glass_iou([v]) == approx(half[0].sum() / GT[0].sum())


def test_association_outcomes():
    left, right = GT, boxes((2, 20, 0, 18), (22, 38, 20, 48))
    assert matched(left, left[::-1]) == [1, 0]
    assert association_outcomes(left, right, left, right, [(0, 0), (1, 1)]) == ["correct", "correct"]
    assert association_outcomes(left, right, left, right, [(0, 1), (1, 0)]) == ["wrong", "wrong"]
    assert association_outcomes(left, right, left[:1], right, [(0, 0)]) == ["correct", "missed"]
