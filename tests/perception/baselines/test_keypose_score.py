"""KeyPose's pose-score signals and scores, and the validation's choice among them."""
from __future__ import annotations

import numpy as np
import pytest

from studies.baselines.validate_keypose import choose
from perception.baselines.keypose.score import KEYPOSE_SCORES, keypose_score, keypose_signals


def test_signals_follow_the_stereo_geometry():
    points = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 0.5]])
    s = keypose_signals(points, 0.002, spread_px2=np.array([4.0, 4.0]), disparity_spread_px2=np.array([1.0, 0.0]),
                        full_disparity_px=np.array([50.0, 100.0]), fx=500.0)
    lateral = np.array([1.0 * 2 / 500, 0.5 * 2 / 500])
    depth = np.array([1.0 * 1 / 50, 0.0])
    assert s["heatmap_spread_px"] == pytest.approx(2.0)
    assert s["disparity_spread_px"] == pytest.approx(0.5)
    assert s["keypoint_sigma_m"] == pytest.approx(np.hypot(lateral, depth).mean())
    assert s["fit_rms_m"] == 0.002


@pytest.mark.parametrize("score", KEYPOSE_SCORES)
def test_scores_fall_as_the_uncertainty_grows(score):
    sure = {"fit_rms_m": 0.001, "heatmap_spread_px": 1.0, "disparity_spread_px": 0.5, "keypoint_sigma_m": 0.002}
    unsure = {k: 3 * v for k, v in sure.items()}
    assert 0 < keypose_score(unsure, score) < keypose_score(sure, score) <= 1


def test_unknown_score_is_refused():
    with pytest.raises(ValueError, match="unknown KeyPose score"):
        keypose_score({}, "confidence")
    from perception.baselines.keypose.estimator import KeyPoseEstimator
    with pytest.raises(ValueError, match="unknown KeyPose score"):
        KeyPoseEstimator(device="cpu", score="confidence")


def test_choice_takes_the_smallest_gap_and_keeps_the_default_on_ties():
    def table(gap):
        return {"mean": {"gap_10deg5cm": gap}}
    tables = {s: table(5.0) for s in KEYPOSE_SCORES}
    assert choose(tables, "disparity_spread") == "disparity_spread"
    tables["keypoint_sigma"] = table(2.0)
    assert choose(tables, "fit_rms") == "keypoint_sigma"
