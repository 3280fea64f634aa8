import numpy as np
import pytest

from eval.depth_metrics import DepthStats, depth_metrics


def test_hand_computed_values_with_a_hole():
    gt = np.array([[0.5, 0.5], [0.5, 0.5], [0.8, 0.0]])
    pred = np.array([[0.5, 0.52], [0.0, 0.6], [0.1, 0.3]])
    mask = np.array([[1, 1], [1, 1], [0, 1]], bool)        # last row: outside mask / no ground truth
    m = depth_metrics(pred, gt, mask)
    err = np.array([0.0, 0.02, -0.5, 0.1])                 # the hole counts as depth 0
    assert m["n_pixels"] == 4 and m["coverage"] == 0.75
    assert m["rmse"] == pytest.approx(np.sqrt(np.mean(err ** 2)))
    assert m["mae"] == pytest.approx(np.mean(np.abs(err)))
    assert m["rel"] == pytest.approx(np.mean(np.abs(err) / 0.5))
    # ratios 1, 1.04, inf, 1.2
    assert (m["delta_1.05"], m["delta_1.10"], m["delta_1.25"]) == (0.5, 0.5, 0.75)


def test_ignoring_holes_and_pooling_images():
    gt = np.full((2, 2), 1.0)
    pred = np.array([[1.0, 1.2], [0.0, np.nan]])
    m = depth_metrics(pred, gt, missing="ignore")
    assert m["n_pixels"] == 2 and m["coverage"] == 0.5
    assert m["mae"] == pytest.approx(0.1) and m["delta_1.25"] == 1.0
    s = DepthStats().add(pred[:1], gt[:1]).add(pred[1:], gt[1:])
    assert s.metrics() == depth_metrics(pred, gt)
    assert np.isnan(depth_metrics(pred, gt, np.zeros((2, 2), bool))["rmse"])
    with pytest.raises(ValueError):
        depth_metrics(pred, gt, missing="drop")
