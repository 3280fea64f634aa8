"""The pose solver on exact ground-truth NOCS from the renderer's ray caster (no path tracing).

A hand-placed bottle, cup and mug (tests/envs/render_fixtures) seen by a 320x240 rig: the
decoupled solver must recover each pose to < 1 deg (y-axis angle for bottle/cup) and < 5 mm and
the NOCS scale ||extents|| to < 2 %, with and without the back-view maps, from dense masks and
from the estimator's sampling (M = 256 crop pixel centres per view at 640x480).
"""
from __future__ import annotations

import numpy as np
import pytest

from assets import SYMMETRIC, model_points_nocs
from envs.camera import Intrinsics
from envs.gt_maps import truth_at_pixels, view_truth
from eval.rotation import rotation_error_deg
from perception.crops import stereo_boxes
from perception.stereopose.solver import PoseSolver, pnp_correspondences, solve, triangulate_matches
from perception.stereopose.solver_geometry import depth_rescale_factor
from perception.stereopose.solver_pnp import solve_pnp_ransac
from perception.stereopose.solver_types import PoseSolution, SolverConfig, StereoCorrespondences
from tests.conftest import SOLVER_H, SOLVER_W, dense_input, true_pose

W, H = SOLVER_W, SOLVER_H


def assert_recovers(result, spec, k: int, deg: float = 1.0, mm: float = 5.0, scale: float = 0.02) -> None:
    assert isinstance(result, PoseSolution), getattr(result, "reason", result)
    asset = spec.objects[k].asset
    R, t = true_pose(spec, k)
    rot = float(rotation_error_deg(R, result.R, SYMMETRIC[asset.category]))
    assert rot < deg, f"{asset.category}: rotation error {rot:.3f} deg"
    assert np.linalg.norm(result.t - t) < mm * 1e-3, f"{asset.category}: translation error {result.t - t}"
    assert abs(result.scale / asset.nocs_scale - 1) < scale, f"{asset.category}: scale {result.scale} vs {asset.nocs_scale}"
    # the default 'trimmed' extents drop 2 % of the shape points at each end of each axis: on exact
    # shape points that is ~4.5 % small for bottles and cups (mugs keep the span)
    np.testing.assert_allclose(result.extents, asset.extents, rtol=0.05 if SYMMETRIC[asset.category] else 0.03)
    assert 0 < result.score <= 1


@pytest.mark.parametrize("k", [0, 1], ids=["bottle", "cup"])
def test_span_extents_are_the_tight_box_of_the_shape(scene, k):
    result = solve(dense_input(scene, k), SolverConfig(extents_from="span"))
    np.testing.assert_allclose(result.extents, scene[1].objects[k].asset.extents, rtol=0.03)


@pytest.mark.parametrize("k", [0, 1, 2], ids=["bottle", "cup", "mug"])
def test_decoupled_recovers_pose_and_scale(scene, k):
    result = solve(dense_input(scene, k), SolverConfig())
    assert_recovers(result, scene[1], k)
    assert result.info["matches_back"] > 0 and result.info["pnp_points"] > result.info["n_left"]


@pytest.mark.parametrize("k", [0, 2], ids=["bottle", "mug"])
def test_works_without_back_view_correspondences(scene, k):
    no_back_maps = solve(dense_input(scene, k, with_back=False))
    assert_recovers(no_back_maps, scene[1], k)
    assert no_back_maps.info["matches_back"] == 0 and no_back_maps.info["pnp_points"] == no_back_maps.info["n_left"]
    back_only_in_stereo = solve(dense_input(scene, k), SolverConfig(back_in_pnp=False))
    assert_recovers(back_only_in_stereo, scene[1], k)
    assert back_only_in_stereo.info["pnp_points"] == back_only_in_stereo.info["n_left"]


@pytest.mark.parametrize("k", [1, 2], ids=["cup", "mug"])
def test_umeyama_mode_on_ground_truth(scene, k):
    assert_recovers(solve(dense_input(scene, k), SolverConfig(mode="umeyama")), scene[1], k)


def test_depth_rescale_repairs_a_wrong_scale(scene):
    """With a scale 5 % off, PnP alone puts the mug ~5 % too far; the depth rescale fixes t."""
    data, config = dense_input(scene, 2), SolverConfig()
    R, t = true_pose(scene[1], 2)
    tri = triangulate_matches(data, config, {})
    uv, centred = pnp_correspondences(data, config)
    s = 1.05 * scene[1].objects[2].asset.nocs_scale
    pnp = solve_pnp_ransac(s * centred, uv, data.K, 3.0, 100, 0.999, 0.5)
    assert np.linalg.norm(pnp.t - t) > 0.015
    k = depth_rescale_factor(tri.points, tri.nocs, pnp.R, pnp.t, s, trim=0.1)
    assert np.linalg.norm(k * pnp.t - t) < 0.003
    assert abs(k - 1 / 1.05) < 0.01


def sampled_input(scene, k: int, m: int = 256, crop: int = 128) -> StereoCorrespondences:
    """The estimator's sampling at 640x480: m random mask pixel centres of 128 px crops per view."""
    renderer, spec, _, _ = scene
    intr = Intrinsics(640, 480, spec.rig.intrinsics.fx * 2)
    views = {}
    truths = {}
    for name, T_wc in (("left", spec.rig.T_world_left), ("right", spec.rig.T_world_right)):
        full = view_truth(renderer.caster, spec.objects, intr, T_wc, with_back=False)
        truths[name] = full.instance_mask == k + 1
    boxes = stereo_boxes(truths["left"], truths["right"], margin=1.25)
    for v, (name, T_wc) in enumerate((("left", spec.rig.T_world_left), ("right", spec.rig.T_world_right))):
        uv = boxes[v].pixel_centres(crop)
        truth = truth_at_pixels(renderer.caster, spec.objects, intr.K, T_wc, uv)
        inside = np.nonzero(truth.index == k)[0]
        pick = np.random.default_rng([k, v]).choice(inside, m, replace=False)
        views[name] = (uv[pick], truth.front[pick], truth.back[pick])
    asset = spec.objects[k].asset
    return StereoCorrespondences(views["left"][0], views["right"][0], views["left"][1], views["right"][1], intr.K,
                                 spec.rig.baseline, asset.category, views["left"][2], views["right"][2],
                                 shape=model_points_nocs(asset), pixel_scale=boxes[0].size / crop)


@pytest.mark.parametrize("k", [0, 2], ids=["bottle", "mug"])
def test_recovers_pose_from_sparse_crop_samples(scene, k):
    data = sampled_input(scene, k)
    assert_recovers(solve(data), scene[1], k)
    assert_recovers(solve(data, SolverConfig(back_in_pnp=False)), scene[1], k)


def test_non_finite_rows_are_dropped_and_results_are_deterministic(scene):
    data = dense_input(scene, 1)
    rng = np.random.default_rng(3)
    for name in ("left_front", "right_front", "left_back"):
        q = getattr(data, name).copy()
        q[rng.random(len(q)) < 0.2] = np.nan
        setattr(data, name, q)
    first, second = PoseSolver()(data), PoseSolver()(data)
    assert_recovers(first, scene[1], 1)
    np.testing.assert_array_equal(first.R, second.R)
    np.testing.assert_array_equal(first.t, second.t)
