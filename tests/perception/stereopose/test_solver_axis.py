"""Axis refinement after PnP (solver_axis, SolverConfig.axis_refine) and the mug box with the prior
(solver_geometry.mug_box, SolverConfig.mug_extents)."""
from __future__ import annotations

import numpy as np
import pytest

from assets import load_prior
from perception.stereopose.solver import refine_axis, solve, triangulate_matches
from perception.stereopose.solver_axis import align_axis, minimal_rotation, stereo_y_axis
from perception.stereopose.solver_geometry import mug_box, shape_extents
from perception.stereopose.solver_types import PoseSolution, SolverConfig
from physics.transforms import rot_y
from tests.conftest import dense_input, true_pose


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(np.dot(a, b)) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_minimal_rotation_takes_a_onto_b_including_opposite_vectors():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        R = minimal_rotation(a, b)
        np.testing.assert_allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-9)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) > 0
        # the smallest turn: the direction perpendicular to both is kept
        n = np.cross(a, b)
        np.testing.assert_allclose(R @ n, n, atol=1e-9)
    a = np.array([0.0, 1.0, 0.0])
    R = minimal_rotation(a, -a)
    np.testing.assert_allclose(R @ a, -a, atol=1e-9)
    assert np.linalg.det(R) > 0


def test_stereo_y_axis_recovers_the_axis_despite_noise_and_outliers():
    rng = np.random.default_rng(1)
    R, s, t = random_rotation(rng), 0.2, np.array([0.05, -0.02, 0.6])
    q = rng.uniform(0.3, 0.7, size=(400, 3))
    points = s * (q - 0.5) @ R.T + t + rng.normal(scale=0.001, size=(400, 3))
    q_noisy = q.copy()
    q_noisy[:40, 1] = rng.uniform(0, 1, 40)  # 10 % wrong NOCS y
    axis = stereo_y_axis(points, q_noisy, s)
    assert angle_deg(axis, R[:, 1]) < 1.0
    assert stereo_y_axis(points[:5], q[:5], s) is None


def test_align_axis_keeps_the_yaw_and_picks_the_nearer_sign():
    R = rot_y(0.7)
    tilt = minimal_rotation(np.array([0.0, 1.0, 0.0]), np.array([0.1, 1.0, 0.0]))
    aligned, turn = align_axis(R, -(tilt @ np.array([0.0, 1.0, 0.0])))
    np.testing.assert_allclose(aligned, tilt @ R, atol=1e-9)
    assert abs(turn - np.degrees(np.arctan(0.1))) < 1e-6
    assert align_axis(R, None) == (R, 0.0)


@pytest.mark.parametrize("refine", ["stereo_y", "umeyama"])
@pytest.mark.parametrize("k", [0, 2], ids=["bottle", "mug"])
def test_refinement_repairs_a_tilted_pnp_axis_on_exact_nocs(scene, k, refine):
    data = dense_input(scene, k)
    config = SolverConfig(axis_refine=refine)
    R_true, _ = true_pose(scene[1], k)
    tri = triangulate_matches(data, config, {})
    s = scene[1].objects[k].asset.nocs_scale
    tilted = minimal_rotation(R_true[:, 1], R_true[:, 1] + np.array([0.15, 0.0, 0.05])) @ R_true
    assert angle_deg(tilted[:, 1], R_true[:, 1]) > 8
    info: dict = {}
    refined = refine_axis(tilted, tri, s, data, config, info)
    assert angle_deg(refined[:, 1], R_true[:, 1]) < 1.0
    assert info["axis_refined"] and info["axis_turn_deg"] > 7
    # the turn is the smallest one: the mug's yaw about its axis comes back with the axis
    if k == 2:
        assert np.degrees(np.arccos(np.clip((np.trace(refined.T @ R_true) - 1) / 2, -1, 1))) < 1.5
    kept = refine_axis(tilted, tri, s, data, SolverConfig(axis_refine=refine, axis_refine_max_deg=5.0), {})
    np.testing.assert_array_equal(kept, tilted)
    other = SolverConfig(axis_refine=refine, axis_refine_categories="cup")
    np.testing.assert_array_equal(refine_axis(tilted, tri, s, data, other, {}), tilted)


def test_solves_with_refinement_keep_the_exact_pose(scene):
    for k in (0, 2):
        plain = solve(dense_input(scene, k))
        refined = solve(dense_input(scene, k), SolverConfig(axis_refine="stereo_y"))
        assert isinstance(refined, PoseSolution) and refined.info["axis_refined"]
        assert refined.info["axis_turn_deg"] < 1.0
        assert angle_deg(refined.R[:, 1], plain.R[:, 1]) < 1.0
        assert "axis_turn_deg" not in plain.info


def test_mug_box_with_the_prior():
    prior = load_prior("mug")
    box = shape_extents(prior, 0.2)
    short = box * np.array([0.7, 1.1, 1.0])
    np.testing.assert_array_equal(mug_box(short, prior, 0.2, "reconstruction"), short)
    np.testing.assert_allclose(mug_box(short, prior, 0.2, "prior"), box)
    np.testing.assert_allclose(mug_box(short, prior, 0.2, "larger"), box * np.array([1.0, 1.1, 1.0]))
    np.testing.assert_array_equal(mug_box(short, None, 0.2, "larger"), short)
    with pytest.raises(ValueError, match="mug extents"):
        mug_box(short, prior, 0.2, "biggest")


def test_the_solver_uses_the_prior_box_for_mugs_only(scene):
    from dataclasses import replace

    prior = load_prior("mug")
    mug = solve(replace(dense_input(scene, 2), prior=prior), SolverConfig(mug_extents="prior"))
    np.testing.assert_allclose(mug.extents, shape_extents(prior, mug.scale))
    bottle_data = dense_input(scene, 0)
    bottle = solve(replace(bottle_data, prior=load_prior("bottle")), SolverConfig(mug_extents="prior"))
    np.testing.assert_allclose(bottle.extents, solve(bottle_data).extents)


@pytest.mark.parametrize("field, value", [("mug_extents", "biggest"), ("axis_refine", "pca"),
                                          ("axis_refine_categories", "bottle+vase")])
def test_config_refuses_unknown_choices(field, value):
    with pytest.raises(ValueError, match=field):
        SolverConfig(**{field: value})
