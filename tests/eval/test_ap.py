import numpy as np
import pytest

from eval.ap import TOLERANCE, average_precision, exceeds, mean_ap, meets, within
from eval.rotation import translation_error_cm


def voc_reference_ap(scores, tp, n_gt):
    """The classic VOC/NOCS all-point AP, written out: mrec/mpre with sentinels, envelope, sum,
    with one curve point per distinct score (all predictions scoring at least that much)."""
    scores, tp = np.asarray(scores, float), np.asarray(tp, bool)
    levels = np.unique(scores)[::-1]
    ctp = np.array([np.sum(tp[scores >= s]) for s in levels])
    n = np.array([np.sum(scores >= s) for s in levels])
    rec, prec = ctp / n_gt, ctp / n
    mrec = np.concatenate([[0.0], rec, [1.0]])
    mpre = np.concatenate([[0.0], prec, [0.0]])
    for i in range(len(mpre) - 2, -1, -1):
        mpre[i] = max(mpre[i], mpre[i + 1])
    i = np.flatnonzero(mrec[1:] != mrec[:-1])
    return float(np.sum((mrec[i + 1] - mrec[i]) * mpre[i + 1]))


def test_perfect_ranking_is_exactly_one():
    assert average_precision([0.9, 0.5, 0.1], [True, True, True], 3) == 1.0


def test_a_miss_and_a_false_positive_by_hand():
    # ranks: TP, FP, TP; 3 ground truths (one missed). precision 1, 1/2, 2/3 -> envelope 1, 2/3, 2/3
    # AP = (1 + 2/3) / 3
    assert average_precision([0.9, 0.8, 0.7], [True, False, True], 3) == pytest.approx(5 / 9)


def test_tied_scores_are_one_block():
    # all scores equal: one curve point, precision 2/3 at recall 1 -> AP = 2/3, whatever the order
    # (ranking the record order would give 2/3 for FP, TP, TP but 1 for TP, TP, FP)
    assert average_precision([0.5, 0.5, 0.5], [False, True, True], 2) == pytest.approx(2 / 3)
    assert average_precision([0.5, 0.5, 0.5], [True, True, False], 2) == pytest.approx(2 / 3)
    # a block between distinct scores: TP (.9), then {FP, TP} at .5 -> points (1/3, 1), (2/3, 2/3)
    assert average_precision([0.5, 0.9, 0.5], [True, True, False], 3) == pytest.approx((1 + 2 / 3) / 3)


def test_permuting_predictions_never_changes_ap():
    rng = np.random.default_rng(4)
    for _ in range(30):
        n = int(rng.integers(2, 30))
        scores = rng.integers(0, 4, n) / 4  # few levels: many ties
        tp = rng.random((3, n)) < 0.5
        n_gt = int(tp.sum(1).max() + rng.integers(1, 4))
        perm = rng.permutation(n)
        np.testing.assert_array_equal(average_precision(scores, tp, n_gt),
                                      average_precision(scores[perm], tp[:, perm], n_gt))


def test_thresholds_compare_with_a_tolerance():
    t = np.array([0.1, 0.0, 0.6])
    two = float(translation_error_cm(t, t + [0.02, 0.0, 0.0]))  # 2 cm, rounded up to 2.0000000000000004
    assert two > 2.0 and within(two, 2) and within(5 + 0.9 * TOLERANCE, 5)
    assert not within(5 + 2 * TOLERANCE, 5) and not within(np.nan, 5)
    assert meets(0.25 - 0.9 * TOLERANCE, 0.25) and not meets(0.25 - 2 * TOLERANCE, 0.25)
    assert not exceeds(0.1 + 0.9 * TOLERANCE, 0.1) and exceeds(0.1 + 2 * TOLERANCE, 0.1)
    np.testing.assert_array_equal(within(np.array([[4.0], [6.0]]), np.array([5.0, 7.0])),
                                  [[True, True], [False, True]])


def test_spurious_prediction_ranked_first_and_misses():
    # records: spurious (score .95, FP), gt hit (.9), gt wrong (.6, FP), gt hit (.3), two misses
    # ranks FP TP FP TP: precision 0, 1/2, 1/3, 1/2 -> envelope 1/2, 1/2, 1/2, 1/2
    # n_gt = 5 (3 predicted + 2 misses): AP = (1/2 + 1/2) / 5 = 0.2
    scores = [0.95, 0.9, 0.6, 0.3]
    tp = [False, True, False, True]
    assert average_precision(scores, tp, 5) == pytest.approx(0.2)


def test_rows_are_thresholds_and_agree_with_the_reference_implementation():
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = int(rng.integers(1, 40))
        scores = np.round(rng.random(n), 1)  # many ties
        tp = rng.random((5, n)) < 0.6
        n_gt = int(tp.sum(1).max() + rng.integers(0, 5))
        got = average_precision(scores, tp, n_gt)
        want = [voc_reference_ap(scores, row, n_gt) for row in tp]
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_edge_cases():
    assert np.isnan(average_precision([0.3], [False], 0))    # no ground truth: undefined
    assert average_precision([], [], 4) == 0.0                 # nothing predicted
    with pytest.raises(ValueError):
        average_precision([0.1, 0.2], [True], 1)
    with pytest.raises(ValueError):
        average_precision([0.1, 0.2], [True, True], 1)         # more TPs than ground truths
    assert mean_ap({"bottle": 0.5, "cup": float("nan"), "mug": 0.25}) == pytest.approx(0.375)
    assert np.isnan(mean_ap({}))
