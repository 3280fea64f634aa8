"""Grasp execution in PyBullet: oracle grasps lift, empty grasps and collisions fail with reasons."""
import numpy as np
import pybullet as p
import pytest

from assets import make_asset
from physics.world import PhysicsWorld
from physics.placement import Y_UP
from physics.transforms import invert, make_pose, rotation_about
from grasping.action import make_action
from grasping.execution import FAILURE_REASONS, GraspExecutor, execute_grasp
from grasping.planner import grasp_to_action, plan_grasps
from perception.api import PoseEstimate

T_WORLD_CAMERA = make_pose(rotation_about([1, 0, 0], -2.2), [0.0, -0.5, 0.45])
DOWN = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])       # TCP z = world -z


@pytest.fixture(scope="module")
def cup():
    return make_asset("cup", "test", 0)


@pytest.fixture()
def world(cup):
    w = PhysicsWorld()
    w.reset([cup], np.random.default_rng(0))
    w.place_object(0, make_pose(rotation_about([0, 0, 1], 0.3) @ Y_UP, [0.02, 0.01, 0.5 * cup.extents[1] + 0.002]))
    assert w.settle().ok
    yield w
    w.close()


def _oracle_estimate(world, cup):
    T = invert(T_WORLD_CAMERA) @ world.object_pose(0)
    return PoseEstimate(1, "cup", T[:3, :3], T[:3, 3], cup.extents)


def _side_action(world, width, height=0.05):
    """A horizontal grasp toward the cup's axis from -x, closing along world y."""
    centre = world.object_pose(0)[:3, 3].copy()
    centre[2] = height
    R = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])              # x_tcp = world y, z_tcp = world x
    return make_action(make_pose(R, centre), width)


def test_an_oracle_grasp_lifts_a_standing_cup(world, cup):
    grasps = plan_grasps(_oracle_estimate(world, cup), T_WORLD_CAMERA)
    result = GraspExecutor(world).execute(grasp_to_action(grasps[0]))
    assert result.success and result.reason is None and result.phase == "done"
    assert result.object_index == 0
    assert world.object_lowest_point(0) > 0.1                 # still in the air: lifted 15 cm
    assert 0.0 < result.width < 0.08 and result.steps > 0


def test_a_grasp_at_empty_space_is_an_empty_grasp(world):
    result = execute_grasp(world, make_action(make_pose(DOWN, [-0.2, 0.2, 0.05]), 0.06))
    assert not result.success and result.reason == "empty_grasp" and result.object_index is None
    assert result.width < 0.002


def test_fingers_hitting_the_wall_abort_the_approach(world):
    before = world.object_pose(0)
    result = execute_grasp(world, _side_action(world, width=0.02))
    assert result.reason == "collision_on_approach" and "object 0" in result.detail
    assert np.array_equal(world.object_pose(0), before)     # aborted before anything moved


def test_a_pregrasp_outside_the_workspace_fails_without_motion(world):
    result = execute_grasp(world, make_action(make_pose(DOWN, [0.0, 0.0, 0.45]), 0.05))
    assert result.reason == "out_of_workspace" and result.steps == 0


def test_a_blowup_is_reported_as_the_failure_reason(world):
    p.resetBaseVelocity(world.body_id(0), [0.0, 0.0, 60.0], [0.0, 0.0, 0.0], physicsClientId=world.client)
    result = execute_grasp(world, _side_action(world, width=0.08))
    assert result.reason == "physics_blowup" and result.blowups and "linear_speed" in result.blowups[0]
    assert set(FAILURE_REASONS) >= {result.reason}


def test_trials_are_exact_re_runs_and_restore_the_world(world):
    before = world.object_pose(0)
    executor = GraspExecutor(world)
    action = _side_action(world, width=0.08)
    first, second = executor.trial(action), executor.trial(action)
    assert first.success and second.success
    assert (first.width, first.steps, first.object_index) == (second.width, second.steps, second.object_index)
    assert np.array_equal(world.object_pose(0), before)
    assert p.getNumBodies(physicsClientId=world.client) == 2  # table and cup: the gripper is gone


def test_execute_rejects_a_bad_action_before_touching_the_world(world):
    with pytest.raises(ValueError, match="quaternion is zero"):
        GraspExecutor(world).trial(np.array([0, 0, 0.05, 0, 0, 0, 0, 0.04]))
    assert p.getNumBodies(physicsClientId=world.client) == 2


def test_coupled_fingers_centre_an_off_centre_cup(world, cup):
    from grasping.gripper import Gripper
    T_cup = world.object_pose(0)
    T_cup[1, 3] += 0.008                                       # 8 mm off the TCP along the closing line
    world.place_object(0, T_cup)
    world.settle()
    R = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])          # closing along world y
    centre = world.object_pose(0)[:3, 3].copy()
    gripper = Gripper(world.client, make_pose(R, [centre[0], centre[1] - 0.008, 0.05]), 0.08)
    gripper.close()
    world.step(120)
    q = [s[0] for s in p.getJointStates(gripper.body, [0, 1], physicsClientId=world.client)]
    assert abs(q[0] - q[1]) < 0.001                            # the gear keeps the fingers symmetric ...
    assert abs(world.object_pose(0)[1, 3] - (centre[1] - 0.008)) < 0.002   # ... so the cup is pushed to the TCP
    gripper.remove()


def test_grasp_runs_after_a_saved_state_do_not_depend_on_earlier_trials():
    """Seed 3 of these three objects: before worlds were rebuilt on restore, the first grasp run
    after save_state ended 1 cm away from the same run after two other trials."""
    assets = [make_asset("cup", "test", 0), make_asset("bottle", "test", 0), make_asset("mug", "test", 0)]
    with PhysicsWorld() as world:
        world.reset(assets, np.random.default_rng(3))
        truth = [PoseEstimate(i + 1, a.category, world.object_pose(i)[:3, :3], world.object_pose(i)[:3, 3], a.extents)
                 for i, a in enumerate(assets)]
        actions = [grasp_to_action(g) for e in truth for g in plan_grasps(e, np.eye(4), [x for x in truth if x is not e])[:1]]
        executor, state = GraspExecutor(world), world.save_state()
        ends = []
        for action in actions + actions[::-1]:
            executor.execute(action)
            ends.append(np.stack([world.object_pose(i) for i in world.active_indices()]))
            world.restore_state(state)
        n = len(actions)
        assert n >= 2 and all(np.array_equal(ends[k], ends[2 * n - 1 - k]) for k in range(n))
