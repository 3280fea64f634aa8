"""Pose-score signals: exact on synthetic geometry, and the solver's score follows SolverConfig.score."""
from __future__ import annotations

import numpy as np
import pytest

from physics.transforms import rot_y as rotation_y
from physics.transforms import rotation_about
from perception.stereopose.pose_score import (SCORES, axis_agreement, pose_score, triangulation_inlier_ratio,
                                              view_inlier_ratio)
from perception.stereopose.solver import solve
from perception.stereopose.solver_types import PoseSolution, SolverConfig
from tests.conftest import dense_input

K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
BASELINE = 0.12


def synthetic_views(n: int = 200, seed: int = 0):
    """Centred NOCS, a pose, a scale and the exact left / right pixels of the posed points."""
    rng = np.random.default_rng(seed)
    centred = rng.uniform(-0.3, 0.3, (n, 3))
    R, t, s = rotation_y(0.4), np.array([0.05, -0.02, 0.8]), 0.15
    cam = s * centred @ R.T + t
    left = (cam @ K.T)[:, :2] / cam[:, 2:]
    right_cam = cam - [BASELINE, 0, 0]
    right = (right_cam @ K.T)[:, :2] / right_cam[:, 2:]
    return centred, R, t, s, left, right, cam


def test_view_inlier_ratios_of_the_true_pose_are_one_and_a_wrong_depth_fails_the_right_view():
    centred, R, t, s, left, right, _ = synthetic_views()
    assert view_inlier_ratio(left, centred, R, t, s, K, 1.0) == 1.0
    assert view_inlier_ratio(right, centred, R, t, s, K, 1.0, BASELINE) == 1.0
    # the same pose without the baseline offset is a different camera: every right pixel misses
    assert view_inlier_ratio(right, centred, R, t, s, K, 1.0) == 0.0
    # moving the object 20 % along its ray keeps the left projections of its centre but not the right ones
    far = 1.2 * t
    assert view_inlier_ratio(right, centred, R, far, 1.2 * s, K, 2.0, BASELINE) < 0.1
    assert view_inlier_ratio(left, centred, R, far, 1.2 * s, K, 2.0) == 1.0
    assert view_inlier_ratio(left[:0], centred[:0], R, t, s, K, 1.0) == 0.0


def test_triangulation_inlier_ratio_counts_points_within_the_nocs_tolerance():
    centred, R, t, s, _, _, cam = synthetic_views(100)
    moved = cam.copy()
    moved[:30] += [0.0, 0.0, 0.2 * s]  # 30 points 0.2 s off, beyond a 0.05 s tolerance
    assert triangulation_inlier_ratio(moved, centred + 0.5, R, t, s, 0.05) == pytest.approx(0.7)
    assert triangulation_inlier_ratio(moved, centred + 0.5, R, t, s, 0.25) == 1.0


def test_scores_are_in_unit_range_and_unknown_names_are_refused():
    signals = {"pnp_inlier_ratio": 0.9, "left_inlier_ratio": 0.64, "right_inlier_ratio": 0.25,
               "triangulation_inlier_ratio": 0.5, "axis_agreement": 0.5, "rescale": 1.3}
    assert pose_score(signals, "stereo_inliers") == pytest.approx(0.4)
    assert pose_score(signals, "stereo_rescale") == pytest.approx(0.4 * 0.7)
    assert pose_score(signals, "stereo_triangulation") == pytest.approx(0.2)
    assert pose_score(signals, "pnp_axis") == pytest.approx(0.45)
    assert all(0 <= pose_score(signals, name) <= 1 for name in SCORES)
    with pytest.raises(ValueError, match="unknown pose score 'best'"):
        pose_score(signals, "best")
    with pytest.raises(ValueError, match="SolverConfig.score must be one of"):
        SolverConfig(score="best")


@pytest.mark.parametrize("name", sorted(SCORES))
def test_solver_reports_the_configured_score_of_its_signals(scene, name):  # noqa: F811
    result = solve(dense_input(scene, 2), SolverConfig(score=name, score_signals=True))
    assert isinstance(result, PoseSolution)
    assert result.score == pytest.approx(pose_score(result.info, name))
    # exact NOCS: both views reproject, the triangulated matches sit where the pose puts them
    assert result.info["right_inlier_ratio"] > 0.95 and result.info["left_inlier_ratio"] > 0.95
    assert result.info["triangulation_inlier_ratio"] > 0.9 and result.info["axis_agreement"] > 0.98


def test_axis_agreement_is_one_minus_the_axis_angle_over_90_degrees():
    assert axis_agreement(np.eye(3), rotation_about([1.0, 0.0, 0.0], np.radians(30))) == pytest.approx(2 / 3)
    assert axis_agreement(np.eye(3), rotation_y(1.0)) == pytest.approx(1.0)  # same symmetry axis
    assert axis_agreement(np.eye(3), rotation_about([1.0, 0.0, 0.0], np.radians(120))) == 0.0


def test_signals_are_measured_only_when_asked_for_or_needed(scene):  # noqa: F811
    plain = solve(dense_input(scene, 2), SolverConfig(score="pnp_inliers"))
    assert "right_inlier_ratio" not in plain.info and plain.score == plain.info["pnp_inlier_ratio"]
    needed = solve(dense_input(scene, 2), SolverConfig(score="right_inliers"))
    assert needed.score == needed.info["right_inlier_ratio"]
