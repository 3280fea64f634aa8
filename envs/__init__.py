"""Scenes, Mitsuba rendering, sensors and the gymnasium environment (the PyBullet world is `physics`).

    import gymnasium as gym
    env = gym.make("envs:TransparentGrasp-v0", image_size=[320, 240])
    obs, info = env.reset(seed=0)
"""
from gymnasium.envs.registration import register, registry

ENV_IDS = {
    "TransparentGrasp-v0": {},
    "TransparentGrasp-Bottle-v0": {"categories": ["bottle"]},
    "TransparentGrasp-BottleCup-v0": {"categories": ["bottle", "cup"]},
    "TransparentGrasp-Mug-v0": {"categories": ["mug"]},
}
"""The registered ids: all categories and the paper's category splits."""

MAX_EPISODE_STEPS = 12

for _id, _kwargs in ENV_IDS.items():
    if _id not in registry:
        register(id=_id, entry_point="envs.transparent_grasp_env:TransparentGraspEnv",
                 max_episode_steps=MAX_EPISODE_STEPS, kwargs=_kwargs)
