"""masks="learned": the observation's slots are the trained segmenter's, the truth stays in info."""
import numpy as np
import pytest

from envs.detection import learned_detection
from envs.transparent_grasp_env import TransparentGraspEnv
from perception import Observation

SMALL = dict(image_size=[160, 120], spp=2, num_objects=[2, 2], depth_sensor="heuristic")
SEED = 0
"""A scene in which the segmenter finds objects at this size."""


@pytest.fixture(scope="module")
def scenes():
    """(learned env, its reset, the reset of a default env with the same seed)."""
    learned, default = TransparentGraspEnv(**SMALL, masks="learned"), TransparentGraspEnv(**SMALL)
    try:
        yield learned, learned.reset(seed=SEED), default.reset(seed=SEED)
    finally:
        learned.close(), default.close()


def test_the_slots_are_the_segmenters_on_the_rendered_views(scenes):
    env, (obs, info), _ = scenes
    again = learned_detection(env.segmenter, obs["left_rgb"], obs["right_rgb"], obs["K"], float(obs["baseline"][0]),
                              env.max_objects)
    for key in ("instance_mask", "instance_mask_right", "category", "slot_score"):
        assert np.array_equal(obs[key], again[key]), key
    occupied = obs["category"] >= 0
    assert occupied.any() and set(np.unique(obs["instance_mask"])) - {0} <= set(np.flatnonzero(occupied) + 1)
    assert np.all((obs["slot_score"][occupied] > 0) & (obs["slot_score"][occupied] <= 1))
    assert np.all(obs["slot_score"][~occupied] == 0)
    assert not np.array_equal(obs["instance_mask"], info["gt_masks"]["instance_mask"])
    assert "segment" in env.timings


def test_the_ground_truth_masks_stay_in_info(scenes):
    _, (obs, info), (gt_obs, gt_info) = scenes
    assert np.array_equal(obs["left_rgb"], gt_obs["left_rgb"])        # the same render as the default env
    for key in ("instance_mask", "instance_mask_right"):
        assert np.array_equal(info["gt_masks"][key], gt_obs[key])
        assert np.array_equal(gt_info["gt_masks"][key], gt_obs[key])
    assert [o["slot"] for o in info["objects"]] == [o["slot"] for o in gt_info["objects"]]
    assert set(np.unique(info["gt_masks"]["instance_mask"])) - {0} <= {o["slot"] for o in info["objects"]}


def test_the_observation_fits_its_space_and_the_estimator_view(scenes):
    env, (obs, _), (gt_obs, _) = scenes
    assert env.observation_space.contains(obs)
    view = Observation.from_dict(obs)
    assert np.array_equal(view.slot_score, obs["slot_score"]) and view.copy().slot_score is not view.slot_score
    assert "slot_score" not in gt_obs and Observation.from_dict(gt_obs).copy().slot_score is None
    assert [s for s, _ in view.slots()] == list(np.flatnonzero(obs["category"] >= 0) + 1)
