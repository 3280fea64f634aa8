"""Umeyama + RANSAC and the solver's geometric building blocks on exact synthetic data."""
from __future__ import annotations

import numpy as np
import pytest

from physics.transforms import rotation_about
from perception.stereopose.solver_geometry import (depth_rescale_factor, extents_mode_for, robust_scale,
                                                   shape_extents, spread_ratio, triangulate_rectified, trimmed_mean)
from perception.stereopose.solver_matching import match_views, mutual_nearest
from perception.similarity import SimilarityError, ransac_similarity, umeyama

K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])


def known_similarity(seed: int = 0):
    rng = np.random.default_rng(seed)
    R = rotation_about(rng.normal(size=3), rng.uniform(0.3, 2.5))
    return 0.23, R, np.array([0.05, -0.02, 0.6]), rng.random((200, 3)) - 0.5


def test_umeyama_recovers_a_known_similarity_from_exact_points():
    s, R, t, src = known_similarity()
    s_hat, R_hat, t_hat = umeyama(src, s * src @ R.T + t)
    assert abs(s_hat - s) < 1e-12
    np.testing.assert_allclose(R_hat, R, atol=1e-12)
    np.testing.assert_allclose(t_hat, t, atol=1e-12)


def test_umeyama_never_returns_a_reflection():
    _, _, _, src = known_similarity(1)
    mirrored = src * [-1, 1, 1]
    _, R_hat, _ = umeyama(src, mirrored)
    assert np.linalg.det(R_hat) > 0.999


def test_ransac_similarity_ignores_outliers():
    s, R, t, src = known_similarity(2)
    dst = s * src @ R.T + t
    rng = np.random.default_rng(5)
    bad = rng.random(len(src)) < 0.4
    step = rng.normal(size=(bad.sum(), 3))
    dst[bad] += rng.uniform(0.1, 0.3, (bad.sum(), 1)) * step / np.linalg.norm(step, axis=1, keepdims=True)
    fit = ransac_similarity(src, dst, np.random.default_rng(0))
    assert abs(fit.scale - s) < 1e-9
    np.testing.assert_allclose(fit.R, R, atol=1e-9)
    assert fit.inliers[~bad].all() and fit.inliers.sum() < len(src)


def test_ransac_similarity_gives_up_on_noise_and_on_coincident_points():
    rng = np.random.default_rng(0)
    with pytest.raises(SimilarityError, match="inlier ratio"):
        ransac_similarity(rng.random((100, 3)), rng.random((100, 3)), rng)
    with pytest.raises(SimilarityError, match="degenerate"):
        ransac_similarity(np.zeros((50, 3)), rng.random((50, 3)), rng)


def test_triangulation_inverts_the_rectified_projection():
    rng = np.random.default_rng(0)
    cam = rng.uniform([-0.2, -0.2, 0.4], [0.2, 0.2, 1.0], (50, 3))
    left = (cam @ K.T)[:, :2] / cam[:, 2:]
    right = ((cam - [0.12, 0, 0]) @ K.T)[:, :2] / cam[:, 2:]
    points, disparity = triangulate_rectified(left, right, K, 0.12)
    np.testing.assert_allclose(points, cam, atol=1e-12)
    assert np.all(disparity > 0)
    bad, _ = triangulate_rectified(left, left, K, 0.12)
    assert np.all(np.isnan(bad[:, 2]))


def test_robust_scale_is_exact_and_ignores_a_minority_of_outliers():
    s, R, t, q = known_similarity(3)
    points = s * q @ R.T + t
    rng = np.random.default_rng(1)
    assert abs(robust_scale(points, q + 0.5, rng, 3000, 0.1)[0] - s) < 1e-12
    points[:20] += rng.normal(0, 0.05, (20, 3))
    assert abs(robust_scale(points, q + 0.5, rng, 3000, 0.1)[0] / s - 1) < 0.02
    assert np.isnan(robust_scale(points, np.full_like(q, 0.5), rng, 100, 0.1)[0])


def test_depth_rescale_factor_moves_t_along_its_ray():
    s, R, t, q = known_similarity(4)
    points = s * q @ R.T + t
    k = depth_rescale_factor(points, q + 0.5, R, 1.1 * t, s, trim=0.1)
    np.testing.assert_allclose(k * 1.1 * t, t, atol=1e-12)


def test_extents_and_helpers():
    cube = np.array([[x, y, z] for x in (0.3, 0.7) for y in (0.1, 0.9) for z in (0.4, 0.6)])
    np.testing.assert_allclose(shape_extents(cube, 0.5), [0.2, 0.4, 0.1])
    np.testing.assert_allclose(shape_extents(cube + [0.1, 0, 0], 0.5, "symmetric"), [0.3, 0.4, 0.1])
    stray = np.concatenate([np.repeat(cube, 50, axis=0), [[3.0, 3.0, 3.0]]])  # one stray point in 401
    np.testing.assert_allclose(shape_extents(stray, 0.5, "trimmed", 0.01), [0.2, 0.4, 0.1])
    assert np.all(shape_extents(stray, 0.5, "span") > 1.0)
    with pytest.raises(ValueError, match="unknown extents mode"):
        shape_extents(cube, 0.5, "hull")
    # trimming is for the axis-symmetric categories; a mug's thin handle is an extreme part to keep
    assert [extents_mode_for(c, "trimmed") for c in ("bottle", "cup", "mug")] == ["trimmed", "trimmed", "span"]
    assert extents_mode_for("mug", "symmetric") == "symmetric"
    assert trimmed_mean(np.array([1.0, 2, 3, 4, 100]), 0.2) == 3.0
    assert spread_ratio(np.outer(np.arange(10.0), [1, 2, 3]))[1] < 1e-12


def test_mutual_nearest_and_subpixel_refinement():
    """A right grid offset by a fraction of a pixel: mutual NN pairs plus refinement recover it."""
    v, u = np.mgrid[0:20, 0:20]
    uv = np.stack([u.ravel(), v.ravel()], 1).astype(float)
    nocs_of = lambda p: np.stack([0.01 * p[:, 0], 0.01 * p[:, 1], 0.002 * p[:, 0] * p[:, 1] / 20], 1)  # noqa: E731
    left_uv, right_uv = uv + [30.0, 0.0], uv
    q_left = nocs_of(uv + 0.37)                  # left pixel i sees the point at right position uv_i + 0.37
    q_right = nocs_of(uv)
    left, right, _ = mutual_nearest(q_left, q_right, 0.05)
    assert len(left) > 300
    m = match_views(q_left, left_uv, q_right, right_uv, 0.05, epipolar_tol=1.0, subpixel=True)
    inner = np.all((uv[m.left] > 1) & (uv[m.left] < 18), axis=1)
    expected = uv[m.left] + 0.37
    assert np.abs(m.right_uv[inner] - expected[inner]).max() < 0.05
    coarse = match_views(q_left, left_uv, q_right, right_uv, 0.05, epipolar_tol=1.0, subpixel=False)
    assert np.abs(coarse.right_uv - (uv[coarse.left] + 0.37)).max() > 0.3
