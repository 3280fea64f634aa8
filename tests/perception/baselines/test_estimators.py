"""The registered baselines run end to end on an env observation with tiny random-weight
checkpoints and return well-formed estimates or reasons."""
import dataclasses

import numpy as np
import pytest

from perception import Observation, list_estimators, make_estimator
from perception.training.checkpoint import CheckpointError
from perception.baselines.dfnet.completion import DepthCompleter


def _kwargs(name, checkpoints):
    if name == "keypose":
        return {"checkpoint": checkpoints["keypose"], "device": "cpu"}
    return {"checkpoint": checkpoints["spd"], "dfnet_checkpoint": checkpoints["dfnet"], "device": "cpu"}


def _check(estimator, obs, estimates):
    slots = {s for s, _ in obs.slots()}
    assert {e.slot for e in estimates} | set(estimator.last_failures) == slots
    for e in estimates:
        assert e.problems() == [], e.problems()
        assert e.category == dict(obs.slots())[e.slot] and e.score > 0


@pytest.mark.parametrize("name", ["spd_completed", "spd_raw", "spd_gtdepth", "keypose"])
def test_registered_baselines_run_end_to_end(name, env_step, tiny_checkpoints):
    assert name in list_estimators()
    obs_dict, info = env_step
    obs = Observation.from_dict(obs_dict)
    estimator = make_estimator(name, **_kwargs(name, tiny_checkpoints))
    assert estimator.name == name
    assert estimator.uses_ground_truth == (name == "spd_gtdepth")
    estimates = estimator.estimate(obs, ground_truth=info) if estimator.uses_ground_truth else estimator.estimate(obs)
    _check(estimator, obs, estimates)
    if name != "keypose":
        assert all(e.extras["depth_source"] in ("completed", "raw", "gt") for e in estimates)


def test_ground_truth_depth_variant_needs_the_maps(env_step, tiny_checkpoints):
    obs_dict, info = env_step
    estimator = make_estimator("spd_gtdepth", **_kwargs("spd_gtdepth", tiny_checkpoints))
    with pytest.raises(ValueError, match="ground_truth_maps=True"):
        estimator.estimate(Observation.from_dict(obs_dict))
    with pytest.raises(ValueError, match="ground_truth_maps=True"):
        estimator.estimate(Observation.from_dict(obs_dict), ground_truth={"objects": info["objects"]})


def test_too_few_depth_points_is_a_miss_with_a_reason(env_step, tiny_checkpoints):
    obs = Observation.from_dict(env_step[0])
    blind = dataclasses.replace(obs, depth=np.zeros_like(obs.depth))
    estimator = make_estimator("spd_raw", **_kwargs("spd_raw", tiny_checkpoints))
    assert estimator.estimate(blind) == []
    assert set(estimator.last_failures) == {s for s, _ in obs.slots()}
    assert all("too few valid depth points" in r for r in estimator.last_failures.values())


def test_completion_returns_full_resolution_depth_in_range(env_step, tiny_checkpoints):
    obs = Observation.from_dict(env_step[0])
    completer = DepthCompleter(tiny_checkpoints["dfnet"], "cpu", network_size=(80, 60))
    depth = completer.complete(obs.left_rgb, obs.depth)
    m = completer.config.model
    assert depth.shape == obs.depth.shape and depth.min() >= m.depth_min and depth.max() <= m.depth_max
    assert np.array_equal(depth[0::2, 0::2], depth[1::2, 1::2])           # 2x2 blocks from the 80 x 60 network


def test_missing_checkpoints_say_how_to_make_them(tmp_path):
    with pytest.raises(CheckpointError, match="spd.train"):
        make_estimator("spd_raw", checkpoint=tmp_path / "none", device="cpu")
    with pytest.raises(CheckpointError, match="keypose.train"):
        make_estimator("keypose", checkpoint=tmp_path / "none", device="cpu")
    with pytest.raises(CheckpointError, match="dfnet.train"):
        DepthCompleter(tmp_path / "none", "cpu")
