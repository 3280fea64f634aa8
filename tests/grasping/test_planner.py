"""Planner: camera-frame estimates in, collision-filtered ranked grasps out (pure, no physics)."""
import numpy as np
import pytest

from physics.placement import Y_ALONG_X, Y_UP
from physics.transforms import invert, make_pose, rotation_about
from grasping.action import parse_action
from grasping.filters import FilterConfig, rejection
from grasping.geometry import gripper_boxes
from grasping.planner import grasp_to_action, plan_grasps
from grasping.shapes import boxes_hit_polytope, object_polytope
from grasping.templates import category_templates
from perception.api import PoseEstimate

T_WORLD_CAMERA = make_pose(rotation_about([1, 0.3, 0], 2.3), [0.4, -0.3, 0.5])
BOTTLE = np.array([0.06, 0.2, 0.06])
CUP = np.array([0.066, 0.11, 0.066])


def _estimate(category, extents, T_world_object, slot=1):
    T = invert(T_WORLD_CAMERA) @ T_world_object
    return PoseEstimate(slot, category, T[:3, :3], T[:3, 3], extents)


def _swept(grasp):
    return gripper_boxes(grasp.pose, grasp.width, sweep=FilterConfig().pregrasp_distance)


def test_grasps_through_the_table_are_filtered_out():
    T_lying = make_pose(rotation_about([0, 0, 1], 0.3) @ Y_ALONG_X, [0.0, 0.0, 0.5 * BOTTLE[0]])
    estimate = _estimate("bottle", BOTTLE, T_lying)
    posed = [T_lying @ t.T_object_tcp for t in category_templates("bottle", BOTTLE)]
    target = object_polytope("bottle", T_lying, BOTTLE)
    reasons = [rejection(T, 0.08, target, []) for T in posed]
    assert "table" in reasons and "from_below" in reasons
    grasps = plan_grasps(estimate, T_WORLD_CAMERA)
    assert grasps and len(grasps) < len(posed)
    for g in grasps:
        assert g.pose[2, 2] <= FilterConfig().max_upward
        assert all(box.lowest_z() >= FilterConfig().table_margin for box in _swept(g).values())
    assert grasps[0].pose[2, 2] < -0.95                      # a lying bottle is best taken from above


def test_grasps_avoid_the_other_objects_boxes():
    T_cup = make_pose(Y_UP, [0.0, 0.0, 0.5 * CUP[1]])
    alone = plan_grasps(_estimate("cup", CUP, T_cup), T_WORLD_CAMERA)
    T_other = make_pose(Y_UP, [0.09, 0.0, 0.5 * BOTTLE[1]])
    other = _estimate("bottle", BOTTLE, T_other, slot=2)
    crowded = plan_grasps(_estimate("cup", CUP, T_cup), T_WORLD_CAMERA, [other])
    assert 0 < len(crowded) < len(alone)
    obstacle = object_polytope("bottle", T_other, BOTTLE)
    for g in crowded:
        for box in _swept(g).values():
            assert not boxes_hit_polytope(box.centre[None], box.R[None], box.half[None], obstacle,
                                          FilterConfig().other_margin)[0]


def test_planning_is_independent_of_the_camera_frame():
    T_cup = make_pose(rotation_about([0, 0, 1], 1.0) @ Y_UP, [0.05, 0.02, 0.5 * CUP[1]])
    via_camera = plan_grasps(_estimate("cup", CUP, T_cup), T_WORLD_CAMERA)
    direct = plan_grasps(PoseEstimate(1, "cup", T_cup[:3, :3], T_cup[:3, 3], CUP), np.eye(4))
    assert len(via_camera) == len(direct)
    assert np.allclose([g.score for g in via_camera], [g.score for g in direct])
    for a in via_camera:                                      # same set (ties may swap places)
        assert any(np.allclose(a.pose, b.pose, atol=1e-9) and a.width == b.width for b in direct)


def test_grasps_are_ranked_and_convert_to_valid_actions():
    T_cup = make_pose(Y_UP, [0.0, 0.0, 0.5 * CUP[1]])
    grasps = plan_grasps(_estimate("cup", CUP, T_cup), T_WORLD_CAMERA)
    scores = [g.score for g in grasps]
    assert scores == sorted(scores, reverse=True)
    action = grasp_to_action(grasps[0])
    assert action.shape == (8,) and action.dtype == np.float32
    T, width = parse_action(action)
    assert np.allclose(T, grasps[0].pose, atol=1e-5) and width == pytest.approx(grasps[0].width)


def test_unusable_estimates_and_camera_poses_raise():
    T_cup = make_pose(Y_UP, [0.0, 0.0, 0.06])
    bad = _estimate("cup", CUP, T_cup)
    bad.R[0, 0] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        plan_grasps(bad, T_WORLD_CAMERA)
    with pytest.raises(ValueError, match="T_world_camera"):
        plan_grasps(_estimate("cup", CUP, T_cup), np.eye(3))
