"""PhysicsWorld: settling, canonical frames, determinism, exact save/restore, blow-up reports."""
import numpy as np
import pybullet as p
import pytest

from assets import make_asset
from physics.world import PhysicsWorld
from physics.placement import Y_UP
from physics.transforms import make_pose, rotation_about

CUP, BOTTLE, MUG = ("cup", "test", 0), ("bottle", "test", 0), ("mug", "test", 0)


@pytest.fixture(scope="module")
def assets():
    return [make_asset(*CUP), make_asset(*BOTTLE), make_asset(*MUG)]


@pytest.fixture(scope="module")
def world():
    w = PhysicsWorld()
    yield w
    w.close()


def _poses(world):
    return np.stack([world.object_pose(i) for i in world.active_indices()])


def test_reset_settles_objects_on_the_table(world, assets):
    report = world.reset(assets, np.random.default_rng(1))
    assert report.ok and report.settled, report.problems
    assert world.active_indices() == [0, 1, 2]
    for i in range(3):
        v, w = world.object_velocity(i)
        assert np.linalg.norm(v) < 0.01 and np.linalg.norm(w) < 0.1
        assert -0.001 < world.object_lowest_point(i) < 0.004


def test_standing_cup_lowest_vertex_is_on_the_table(world, assets):
    cup = assets[0]
    world.reset([cup], np.random.default_rng(0))
    world.place_object(0, make_pose(rotation_about([0, 0, 1], 0.7) @ Y_UP, [0.05, -0.02, 0.5 * cup.extents[1] + 0.003]))
    assert world.settle().ok
    T = world.object_pose(0)
    assert T[2, 1] > 0.999                                  # canonical y is up
    lowest = (cup.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min()
    assert -0.0005 < lowest < 0.003                         # the mesh's own bottom touches z = 0
    assert abs(T[2, 3] - 0.5 * cup.extents[1]) < 0.003      # box centre half a height up


def test_object_pose_is_the_canonical_frame_not_the_centre_of_mass(world, assets):
    world.reset([assets[1]], np.random.default_rng(0))
    T = make_pose(rotation_about([1, 2, 3], 0.9), [0.1, 0.2, 0.3])
    world.place_object(0, T)
    assert np.allclose(world.object_pose(0), T, atol=1e-9)
    com_world, _ = p.getBasePositionAndOrientation(world.body_id(0), physicsClientId=world.client)
    com = assets[1].mesh.center_mass
    assert np.linalg.norm(com) > 0.01                       # a bottle's mass sits low: a real offset
    assert np.allclose(com_world, T[:3, :3] @ com + T[:3, 3], atol=1e-9)
    pos, quat = world.object_pos_quat(0)
    assert np.allclose(pos, T[:3, 3]) and np.isclose(np.linalg.norm(quat), 1.0)


def test_same_seed_gives_bit_identical_poses_on_a_fresh_world(world, assets):
    world.reset(assets, np.random.default_rng(7))
    first = _poses(world)
    with PhysicsWorld() as fresh:
        fresh.reset(assets, np.random.default_rng(7))
        assert np.array_equal(_poses(fresh), first)
    world.reset(assets, np.random.default_rng(8))
    assert not np.array_equal(_poses(world), first)
    world.reset(assets, np.random.default_rng(7))           # a used world forgets its past
    assert np.array_equal(_poses(world), first)


def test_save_and_restore_give_identical_re_runs(world, assets):
    world.reset(assets, np.random.default_rng(2))
    state = world.save_state()
    saved = _poses(world)
    runs = []
    for _ in range(2):
        p.resetBaseVelocity(world.body_id(0), [0.4, 0.1, 0.0], [0.0, 0.0, 3.0], physicsClientId=world.client)
        world.step(120)
        runs.append(_poses(world))
        world.restore_state(state)
        assert np.array_equal(_poses(world), saved)
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], saved)
    world.discard_state(state)


def _drop_a_box_on(world, index: int, offset) -> np.ndarray:
    """Add a box above object `index`, let it fall and push, remove it (as a gripper trial does);
    the object poses after that."""
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02, 0.02, 0.02], physicsClientId=world.client)
    above = world.object_pose(index)[:3, 3] + np.array([*offset, 0.12])
    box = p.createMultiBody(0.3, shape, basePosition=above.tolist(), physicsClientId=world.client)
    world.step(150)
    p.removeBody(box, physicsClientId=world.client)
    world.step(30)
    return _poses(world)


def test_restored_runs_do_not_depend_on_what_ran_before(world, assets):
    """A run repeated after a different run (a body added and removed, as a gripper is) is
    bit-identical, and a discarded state is refused. The case that failed before restore rebuilt
    the world (a gripper's trials) is tests/grasping/test_execution.py; this box scene passed
    then too."""
    world.reset(assets, np.random.default_rng(4))
    state = world.save_state()
    first = _drop_a_box_on(world, 1, (0.01, 0.0))
    world.restore_state(state)
    other = _drop_a_box_on(world, 0, (-0.015, 0.01))
    world.restore_state(state)
    again = _drop_a_box_on(world, 1, (0.01, 0.0))
    world.restore_state(state)
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    world.discard_state(state)
    with pytest.raises(ValueError, match="unknown or discarded"):
        world.restore_state(state)


def test_blowup_is_detected_and_reported(world, assets):
    world.reset(assets[:2], np.random.default_rng(3))
    assert world.check_blowup() == []
    p.resetBaseVelocity(world.body_id(1), [0.0, 40.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=world.client)
    found = world.check_blowup()
    assert [(b.index, b.kind) for b in found] == [(1, "linear_speed")] and found[0].value == pytest.approx(40.0)
    world.place_object(0, make_pose(np.eye(3), [0.0, 0.0, -0.3]))
    kinds = {(b.index, b.kind) for b in world.check_blowup()}
    assert (0, "below_table") in kinds
    assert any("object 0" in s for s in world.scene_problems())


def test_an_object_off_the_table_is_reported(world, assets):
    world.reset(assets[:1], np.random.default_rng(4))
    world.place_object(0, make_pose(Y_UP, [0.8, 0.0, 0.2]))
    report = world.settle()
    assert not report.ok
    assert any("object 0" in problem for problem in report.problems)


def test_remove_object_keeps_the_other_indices(world, assets):
    world.reset(assets, np.random.default_rng(5))
    body = world.body_id(2)
    world.remove_object(1)
    assert world.active_indices() == [0, 2] and world.num_objects == 3
    assert world.object_index(body) == 2 and world.object_index(world.table_id) is None
    with pytest.raises(ValueError, match="removed"):
        world.object_pose(1)
    with pytest.raises(ValueError, match="out of range"):
        world.object_pose(3)
    assert world.asset(1) is assets[1]


def test_reset_rejects_a_missing_generator(world, assets):
    with pytest.raises(ValueError, match="Generator"):
        world.reset(assets, 0)
