import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from envs import ENV_IDS
from grasping.planner import grasp_to_action, plan_grasps
from perception import Observation, make_estimator

SMALL = dict(image_size=[96, 72], spp=2, num_objects=[1, 2])


def make(env_id="envs:TransparentGrasp-v0", **kwargs):
    return gym.make(env_id, **{**SMALL, **kwargs})


# the category-split ids differ from the first only in `categories`: end-to-end tier
@pytest.mark.parametrize("env_id", [env_id if k == 0 else pytest.param(env_id, marks=pytest.mark.slow)
                                    for k, env_id in enumerate(ENV_IDS)])
def test_env_checker_passes(env_id):
    env = make(f"envs:{env_id}", depth_sensor="heuristic")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_same_seed_gives_bit_identical_observations():
    a, b = make(), make()
    obs_a, info_a = a.reset(seed=11)
    obs_b, info_b = b.reset(seed=11)
    for key in obs_a:
        assert np.array_equal(obs_a[key], obs_b[key]), key
    assert [o["instance"] for o in info_a["objects"]] == [o["instance"] for o in info_b["objects"]]
    obs_c, _ = a.reset(seed=12)
    assert not np.array_equal(obs_a["left_rgb"], obs_c["left_rgb"])
    a.close(), b.close()


def test_observation_contents_and_ground_truth_in_info_only():
    env = make(ground_truth_maps=True, num_objects=[2, 2])
    obs, info = env.reset(seed=3)
    assert set(obs) == {"left_rgb", "right_rgb", "depth", "instance_mask", "instance_mask_right", "category", "K",
                        "baseline", "T_world_camera"}
    slots = [o["slot"] for o in info["objects"]]
    assert [int(c) for c in obs["category"][:2]] == [("bottle", "cup", "mug").index(o["category"]) for o in info["objects"]]
    assert set(np.unique(obs["instance_mask"])) <= {0, *slots}
    assert info["maps"]["left_front"].shape == (72, 96, 3)
    assert obs["baseline"].shape == (1,) and float(obs["baseline"][0]) == pytest.approx(0.12)
    o = info["objects"][0]
    assert o["R"].shape == (3, 3) and o["t"].shape == (3,) and o["t"][2] > 0
    env.close()


def test_bad_actions_raise_value_errors():
    env = make()
    env.reset(seed=0)
    good = np.array([0.0, 0.0, 0.1, 0, 0, 0, 1, 0.05], np.float32)
    bad = {
        "NaN": np.where(np.arange(8) == 0, np.nan, good),
        "infinite": np.where(np.arange(8) == 7, np.inf, good),
        "quaternion is zero": np.concatenate([good[:3], np.zeros(4), good[7:]]),
        "width": np.concatenate([good[:7], [0.2]]),
        "workspace": np.concatenate([[2.0, 0, 0.1], good[3:]]),
        "shape": good[:5],
    }
    for message, action in bad.items():
        with pytest.raises(ValueError, match=message):
            env.step(action)
        with pytest.raises(ValueError, match=message):
            env.unwrapped.trial(action)
    env.close()



def test_a_closed_env_refuses_reset_and_step_and_reset_refuses_unknown_options():
    from gymnasium.error import ClosedEnvironmentError

    env = make(depth_sensor="heuristic")
    env.reset(seed=0, options={})  # an empty dict is no option at all
    for options, message in ((5, "must be a dict or None, got int"), ({"num_objects": 2}, "'num_objects'")):
        with pytest.raises(ValueError, match=message):
            env.reset(seed=0, options=options)
    action = np.array([0.0, 0.0, 0.1, 0, 0, 0, 1, 0.05], np.float32)
    env.close()
    env.close()  # twice is harmless
    for call in (lambda: env.reset(seed=0), lambda: env.step(action), lambda: env.unwrapped.trial(action)):
        with pytest.raises(ClosedEnvironmentError, match="closed TransparentGraspEnv"):
            call()

def _oracle_action(obs, info):
    o = Observation.from_dict(obs)
    estimates = make_estimator("oracle").estimate(o, info["objects"])
    for e in estimates:
        grasps = plan_grasps(e, o.T_world_camera, [x for x in estimates if x is not e])
        if grasps:
            return grasp_to_action(grasps[0])
    return None


def test_oracle_episode_clears_the_table_and_trial_restores_state():
    env = make(num_objects=[2, 2], depth_sensor="none")
    obs, info = env.reset(seed=5)
    action = _oracle_action(obs, info)
    world = env.unwrapped.world
    poses = [world.object_pose(i) for i in world.active_indices()]
    trial = env.unwrapped.trial(action)
    assert trial["success"] and trial["slot"] in (1, 2)
    assert env.unwrapped.trial(action) == trial  # the same state, the same outcome
    assert all(np.array_equal(world.object_pose(i), p) for i, p in zip(world.active_indices(), poses))
    rewards, terminated, steps = [], False, 0
    while not terminated and steps < 6:
        obs, reward, terminated, truncated, info = env.step(_oracle_action(obs, info))
        rewards.append(reward)
        steps += 1
    assert terminated and sum(rewards) == 2
    assert not obs["instance_mask"].any() and np.all(obs["category"] == -1)
    env.close()


def test_random_action_episode_runs_to_the_time_limit():
    env = make(max_episode_steps=3)
    env.reset(seed=1)
    env.action_space.seed(0)
    truncated = terminated = False
    steps = 0
    while not (truncated or terminated):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward in (0.0, 1.0) and (info["grasp"]["reason"] is None) == (reward == 1.0)
        steps += 1
    assert steps <= 3
    env.close()


@pytest.mark.slow  # end to end: gymnasium's AsyncVectorEnv in two processes
def test_async_vector_env_with_two_workers():
    envs = gym.vector.AsyncVectorEnv([lambda: make(depth_sensor="heuristic") for _ in range(2)])
    obs, infos = envs.reset(seed=[0, 1])
    assert obs["left_rgb"].shape == (2, 72, 96, 3)
    envs.action_space.seed(0)
    obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
    assert rewards.shape == (2,)
    envs.close()


def test_returned_observations_and_infos_are_fresh_copies():
    env = make(num_objects=[1, 1], depth_sensor="heuristic", render_mode="rgb_array")
    obs, info = env.reset(seed=2)
    pristine = {k: v.copy() for k, v in obs.items()}
    for value in obs.values():
        value[...] = 0
    info["objects"][0]["t"][:] = 99.0
    info["objects"].clear()
    assert np.array_equal(env.render(), pristine["left_rgb"])
    far = np.array([0.25, 0.25, 0.3, 1, 0, 0, 0, 0.08], np.float32)  # an empty corner: nothing moves
    obs2, _, _, _, info2 = env.step(far)
    for key, value in pristine.items():
        assert np.array_equal(obs2[key], value), key
    assert len(info2["objects"]) == 1 and np.all(info2["objects"][0]["t"] != 99.0)
    env.close()
