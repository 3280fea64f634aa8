"""Fuzzing the three surfaces a user touches: env arguments, actions, and estimator outputs.

Each must either work or raise a ValueError that names the problem (arguments, actions), or, for
an estimator's output, become valid estimates and per-slot error texts: never anything else.
Bounded to well under a minute on 2 cores.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envs.env_arguments import check_env_arguments
from envs.transparent_grasp_env import TransparentGraspEnv
from eval.estimate_guard import run_estimator
from grasping.action import parse_action
from perception import Observation, PoseEstimate

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
anything = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6))
numberish = st.one_of(st.integers(-20, 300), st.floats(-1e3, 1e4), st.sampled_from([float("nan"), float("inf"), -float("inf")]), anything)


@FAST
@given(categories=st.one_of(st.lists(st.sampled_from(["bottle", "cup", "mug", "bowl", ""]), max_size=4), anything),
       split=st.sampled_from(["train", "test", "val", ""]),
       num_objects=st.one_of(numberish, st.lists(numberish, min_size=0, max_size=3)),
       image_size=st.one_of(st.lists(numberish, min_size=0, max_size=3), numberish),
       fx=st.one_of(st.none(), numberish), baseline=numberish, max_objects=numberish, mask_noise_px=numberish)
def test_env_arguments_are_accepted_or_refused_by_name(categories, split, num_objects, image_size, fx, baseline,
                                                       max_objects, mask_noise_px):
    try:
        args = check_env_arguments(categories, split, num_objects, image_size, fx, baseline, max_objects,
                                   mask_noise_px)
    except ValueError as err:
        assert str(err)
        return
    lo, hi = args.num_objects
    assert 1 <= lo <= hi <= args.max_objects <= 255 and args.categories
    assert 16 <= args.width <= 8192 and 16 <= args.height <= 8192
    assert np.isfinite(args.fx) and args.fx > 0 and 0.005 <= args.baseline <= 0.5 and args.mask_noise_px >= 0


@pytest.fixture(scope="module")
def env():
    env = TransparentGraspEnv(image_size=(64, 48), spp=1, num_objects=(1, 2), depth_sensor="none")
    env.reset(seed=0)
    yield env
    env.close()


actions = st.lists(st.one_of(st.floats(-2.0, 2.0), st.sampled_from([float("nan"), float("inf")])), min_size=0, max_size=9)


@FAST
@given(action=actions)
def test_actions_are_parsed_or_refused_with_a_value_error(action):
    try:
        pose, width = parse_action(np.array(action, np.float64))
    except ValueError as err:
        assert str(err)
        return
    assert np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-6) and 0 <= width <= 0.08


@settings(max_examples=8, deadline=None)
@given(action=st.lists(st.floats(-0.3, 0.3), min_size=8, max_size=8))
def test_accepted_actions_run_a_trial_that_restores_the_world(env, action):
    world = env.world
    before = [world.object_pose(i) for i in world.active_indices()]
    try:
        outcome = env.trial(np.array(action, np.float32))
    except ValueError:
        return
    assert isinstance(outcome["success"], bool)
    assert all(np.array_equal(world.object_pose(i), p) for i, p in zip(world.active_indices(), before))


def _observation() -> Observation:
    mask = np.zeros((12, 16), np.uint8)
    mask[2:6, 2:6], mask[7:10, 9:14] = 1, 2
    return Observation(np.zeros((12, 16, 3), np.uint8), np.zeros((12, 16, 3), np.uint8), np.ones((12, 16), np.float32),
                       mask, mask.copy(), np.array([0, 2, -1], np.int64), np.eye(3), 0.12, np.eye(4))


finite = st.floats(-2, 2)
estimates = st.builds(lambda slot, category, R, t, e, s: PoseEstimate(slot, category, R, t, e, s),
                      st.one_of(st.integers(-1, 3), st.just("1"), st.just(None)),
                      st.sampled_from(["bottle", "cup", "mug"]),
                      st.one_of(st.just(np.eye(3)), st.lists(st.floats(allow_nan=True), min_size=9, max_size=9)
                                .map(lambda v: np.reshape(v, (3, 3)))),
                      st.lists(st.one_of(finite, st.floats(allow_nan=True, allow_infinity=True)), min_size=3,
                               max_size=3),
                      st.lists(st.one_of(st.floats(-0.1, 0.3), st.just(float("nan"))), min_size=3, max_size=3),
                      st.floats(allow_nan=True, allow_infinity=True))
outputs = st.one_of(anything, st.lists(st.one_of(estimates, anything, st.dictionaries(st.text(max_size=3), anything)),
                                       max_size=5),
                    st.tuples(estimates), st.dictionaries(st.integers(), estimates, max_size=2))


@FAST
@given(output=outputs, raise_midway=st.booleans())
def test_any_estimator_output_becomes_estimates_or_per_slot_errors(output, raise_midway):
    class Returns:
        name = "fuzzed"

        def estimate(self, obs):
            if raise_midway and isinstance(output, list):
                def generate():
                    yield from output
                    raise RuntimeError("midway")
                return generate()
            return output

    info = {"objects": [{"slot": 1}, {"slot": 2}]}
    outcome = run_estimator(Returns(), _observation(), info, timeout_s=None)
    for slot in (1, 2):
        if slot in outcome.valid:
            assert outcome.valid[slot].problems() == [] and outcome.valid[slot].slot == slot
        else:
            assert isinstance(outcome.errors[slot], str) and outcome.errors[slot]
    assert all(e.problems() == [] for e in outcome.valid.values())
