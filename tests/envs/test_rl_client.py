"""A real RL client on the env: stable-baselines3's own checker, then a few PPO steps."""
import pytest
from stable_baselines3 import PPO  # in the test extra
from stable_baselines3.common.env_checker import check_env

from envs.transparent_grasp_env import TransparentGraspEnv


@pytest.mark.slow  # end to end: stable-baselines3's checker and PPO
def test_stable_baselines3_checks_and_trains_on_the_env():
    env = TransparentGraspEnv(image_size=(96, 72), spp=2, num_objects=(1, 2), depth_sensor="heuristic")
    check_env(env, warn=True)
    model = PPO("MultiInputPolicy", env, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=8)
    assert model.num_timesteps >= 8
    env.close()
