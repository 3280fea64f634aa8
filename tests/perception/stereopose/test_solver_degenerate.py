"""Degenerate and bad inputs give a SolveFailure with a reason (or a ValueError), never a pose."""
from __future__ import annotations

import numpy as np
import pytest

from perception.stereopose.solver import solve
from perception.stereopose.solver_types import SolveFailure, SolverConfig, StereoCorrespondences

K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
BASELINE = 0.12


def synthetic_object(n: int = 400, seed: int = 0, depth: float = 0.5, scale: float = 0.2):
    """Points on a sphere of NOCS radius 0.3 (front half) seen by both views: pixels and NOCS."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:, 2] = -np.abs(d[:, 2])                      # the half facing the camera
    q = 0.5 + 0.3 * d
    cam = scale * (q - 0.5) + np.array([0.02, -0.01, depth])
    left = (cam @ K.T)[:, :2] / cam[:, 2:]
    right = ((cam - [BASELINE, 0, 0]) @ K.T)[:, :2] / cam[:, 2:]
    return left, right, q


def correspondences(left, right, q_left, q_right=None, category="cup") -> StereoCorrespondences:
    return StereoCorrespondences(left, right, q_left, q_left if q_right is None else q_right, K, BASELINE, category)


def failure(data, config=SolverConfig()) -> str:
    result = solve(data, config)
    assert isinstance(result, SolveFailure), f"expected a failure, got a pose with t = {result.t}"
    return result.reason


def test_synthetic_object_is_solvable():
    """The baseline the degenerate variants below break: exact sphere points give the true scale."""
    left, right, q = synthetic_object()
    for mode in ("decoupled", "umeyama"):
        result = solve(correspondences(left, right, q), SolverConfig(mode=mode))
        assert not isinstance(result, SolveFailure), result.reason
        assert abs(result.scale - 0.2) < 1e-3
        np.testing.assert_allclose(result.t, [0.02, -0.01, 0.5], atol=1e-3)


def test_a_handful_of_pixels():
    left, right, q = synthetic_object(n=6)
    assert failure(correspondences(left, right, q)).startswith("too few points")


def test_collinear_points():
    t = np.linspace(0, 1, 50)[:, None]
    left = np.hstack([200 + 100 * t, 200 + 50 * t])
    q = np.hstack([0.2 + 0.6 * t, 0.3 + 0.3 * t, 0.5 + 0 * t])
    assert failure(correspondences(left, left - [40, 0], q)).startswith("degenerate geometry")


def test_collinear_nocs_with_spread_pixels():
    left, right, _ = synthetic_object()
    t = np.linspace(0, 1, len(left))[:, None]
    q = np.hstack([t, t, t])
    assert failure(correspondences(left, right, q)).startswith("degenerate geometry")


def test_identical_views_have_zero_disparity():
    left, _, q = synthetic_object()
    for mode in ("decoupled", "umeyama"):
        assert failure(correspondences(left, left.copy(), q), SolverConfig(mode=mode)).startswith("too few matches")


def test_negative_disparity_is_not_triangulated():
    left, right, q = synthetic_object()
    assert failure(correspondences(right, left, q)).startswith("too few matches")


def test_all_nan_predictions():
    left, right, q = synthetic_object()
    nan = np.full_like(q, np.nan)
    assert failure(correspondences(left, right, nan)).startswith("too few points")
    bad_uv = left.copy()
    bad_uv[:] = np.inf
    assert failure(correspondences(bad_uv, right, q)).startswith("too few points")


def test_unrelated_views_give_no_pose():
    """Random NOCS in both views (nothing consistent to find) must not produce a pose."""
    left, right, _ = synthetic_object()
    for mode in ("decoupled", "umeyama"):
        for seed in range(3):
            rng = np.random.default_rng(seed)
            data = correspondences(left, right, rng.random((len(left), 3)), rng.random((len(right), 3)))
            failure(data, SolverConfig(mode=mode))


def test_consistent_but_non_rigid_nocs_give_no_pose():
    """Both views agree (exact matches) but NOCS are random per 3D point: no rigid pose exists."""
    left, right, _ = synthetic_object()
    for mode in ("decoupled", "umeyama"):
        for seed in range(3):
            q = np.random.default_rng(seed).random((len(left), 3))
            reason = failure(correspondences(left, right, q), SolverConfig(mode=mode))
            assert "inlier" in reason or "scale" in reason, reason


def test_a_shifted_right_view_is_inconsistent():
    """Right pixels 20 rows off the epipolar line: every match fails the row check."""
    left, right, q = synthetic_object()
    assert failure(correspondences(left, right + [0, 20], q)).startswith("too few matches")


def test_bad_input_shapes_raise():
    left, right, q = synthetic_object()
    with pytest.raises(ValueError, match="left_front"):
        correspondences(left, right, q[:10])
    with pytest.raises(ValueError, match="category"):
        correspondences(left, right, q, category="plate")
    with pytest.raises(ValueError, match="baseline"):
        StereoCorrespondences(left, right, q, q, K, 0.0, "cup")
    with pytest.raises(ValueError, match="mode"):
        SolverConfig(mode="icp")
