"""The registered `stereopose` estimator: checkpoint handling, end-to-end runs, crop plumbing."""
from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

from assets import CATEGORIES, SYMMETRIC, model_points_nocs
from envs.gt_maps import truth_at_pixels, view_truth
from envs.mitsuba_scene import RenderConfig
from envs.renderer import StereoRenderer
from eval.rotation import rotation_error_deg
from perception import Observation, PoseEstimate, make_estimator
from perception.stereopose import CheckpointError, StereoPoseNet, get_config, save_checkpoint
from perception.stereopose.estimator import StereoPoseEstimator, correspondences, prepare_object
from perception.stereopose.solver import solve
from perception.stereopose.solver_types import PoseSolution, SolverConfig
from tests.envs.render_fixtures import small_rig, three_object_scene
from tests.perception.stereopose.conftest import tiny_config


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    return save_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny", StereoPoseNet(tiny_config()))


@pytest.fixture(scope="module")
def env_observation():
    env = gym.make("envs:TransparentGrasp-v0", image_size=[160, 120], spp=2, depth_sensor="none", num_objects=3)
    obs, info = env.reset(seed=3)
    env.close()
    return Observation.from_dict(obs), info


def test_runs_end_to_end_on_an_env_observation(tiny_checkpoint, env_observation):
    obs, _ = env_observation
    for kwargs, name in (({}, "stereopose"), ({"mode": "umeyama"}, "stereopose_umeyama"),
                         ({"use_back": False}, "stereopose_noback"), ({"spec": "stereopose_refined"},
                                                                      "stereopose_refined")):
        spec = kwargs.pop("spec", "stereopose")
        est = make_estimator(spec, checkpoint=str(tiny_checkpoint), device="cpu", **kwargs)
        assert isinstance(est, StereoPoseEstimator) and est.name == name
        estimates = est.estimate(obs)
        slots = {s for s, _ in obs.slots()}
        assert len(slots) == 3
        for e in estimates:
            assert isinstance(e, PoseEstimate) and e.problems() == [] and 0 <= e.score <= 1
            assert e.extras["latency_s"] >= e.extras["solver_s"] >= 0
        failures = est.last_failures
        assert {e.slot for e in estimates} | set(failures) == slots
        assert not {e.slot for e in estimates} & set(failures)
        assert all(isinstance(r, str) and r for r in failures.values())
        report = est.last_report
        assert report["objects"] == 3 and report["network_s"] > 0 and set(report["solver_s"]) <= slots


def test_the_refined_estimator_refines_the_axis_and_keeps_other_overrides(tiny_checkpoint):
    from perception.stereopose.estimator import REFINED_SOLVER

    est = make_estimator("stereopose_refined", checkpoint=str(tiny_checkpoint), device="cpu",
                         solver={"max_rescale": 0.5})
    assert est.name == "stereopose_refined"
    assert est.solver_config.axis_refine == REFINED_SOLVER["axis_refine"] != SolverConfig().axis_refine
    assert est.solver_config.max_rescale == 0.5
    plain = make_estimator("stereopose", checkpoint=str(tiny_checkpoint), device="cpu")
    assert plain.solver_config.axis_refine == "none"
    umeyama = make_estimator("stereopose_refined", checkpoint=str(tiny_checkpoint), device="cpu",
                             solver=SolverConfig(max_rescale=0.4), mode="umeyama")
    assert umeyama.name == "stereopose_refined_umeyama" and umeyama.solver_config.max_rescale == 0.4


def test_batched_and_one_by_one_forward_passes_agree(tiny_checkpoint, env_observation):
    obs, _ = env_observation
    batched = StereoPoseEstimator(tiny_checkpoint, device="cpu")
    single = StereoPoseEstimator(tiny_checkpoint, device="cpu", max_batch=1)
    a, b = batched.estimate(obs), single.estimate(obs)
    assert batched.last_failures.keys() == single.last_failures.keys()
    for x, y in zip(a, b):
        np.testing.assert_allclose(x.t, y.t, atol=1e-4)


def test_missing_checkpoint_names_the_path_and_the_command(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(CheckpointError, match="perception.stereopose.train") as err:
        StereoPoseEstimator(missing, device="cpu")
    assert str(missing) in str(err.value)


def test_incompatible_checkpoint_is_refused(tiny_checkpoint, tmp_path):
    bad = save_checkpoint(tmp_path / "bad", StereoPoseNet(tiny_config()))
    other = json.loads((bad / "config.json").read_text())
    other["model"]["feature_channels"] = 8
    (bad / "config.json").write_text(json.dumps(other))
    with pytest.raises(CheckpointError, match="does not match"):
        StereoPoseEstimator(bad, device="cpu")
    no_back = save_checkpoint(tmp_path / "front_only", StereoPoseNet(tiny_config("model.back_view=false")))
    with pytest.raises(ValueError, match="use_back=False"):
        StereoPoseEstimator(no_back, device="cpu")
    assert StereoPoseEstimator(no_back, device="cpu", use_back=False).name == "stereopose_noback"


def masks_only_observation(width: int = 320, height: int = 240):
    """(renderer, spec, observation) of the three-object test scene: exact instance masks of both
    views, black images, no depth (the estimator's crop plumbing needs no more)."""
    renderer = StereoRenderer(RenderConfig(width=width, height=height, spp=1, max_objects=4), sensor="none")
    spec = three_object_scene(small_rig(width, height), seed=0)
    renderer.scene.load(spec)
    rig = spec.rig
    views = [view_truth(renderer.caster, spec.objects, rig.intrinsics, T, with_back=False)
             for T in (rig.T_world_left, rig.T_world_right)]
    category = np.full(4, -1)
    category[:3] = [CATEGORIES.index(o.asset.category) for o in spec.objects]
    obs = Observation.from_dict({
        "left_rgb": np.zeros((height, width, 3), np.uint8), "right_rgb": np.zeros((height, width, 3), np.uint8),
        "depth": np.zeros((height, width), np.float32), "instance_mask": views[0].instance_mask,
        "instance_mask_right": views[1].instance_mask, "category": category, "K": rig.intrinsics.K,
        "baseline": rig.baseline, "T_world_camera": rig.T_world_left})
    return renderer, spec, obs


@pytest.mark.parametrize("source_size", [None, 96], ids=["direct", "from_96px"])
def test_crops_and_pixel_mapping_with_exact_nocs(source_size):
    """The estimator's crops, sampling and crop -> image mapping, fed exact NOCS instead of the
    network at the sampled pixels, let the solver recover the true poses (also when the crops are
    cut at another stored size and resized, as for training shards of another crop size)."""
    renderer, spec, obs = masks_only_observation()
    rig = spec.rig
    config = get_config("cpu")
    S = config.model.crop_size
    for k, (slot, name) in enumerate(obs.slots()):
        crop = prepare_object(obs, slot, name, config, 1.25, config.model.n_sample_points, 0, source_size)
        assert crop.rgb[0].shape == (3, S, S) and crop.pixels[0].max() < S
        nocs = {"reconstruction": model_points_nocs(spec.objects[k].asset)[None]}
        for v, (view, T_wc) in enumerate((("left", rig.T_world_left), ("right", rig.T_world_right))):
            truth = truth_at_pixels(renderer.caster, spec.objects, rig.intrinsics.K, T_wc,
                                    crop.boxes[v].to_full(crop.pixels[v], S))
            for surface in ("front", "back"):
                q = getattr(truth, surface).astype(np.float64)
                q[truth.index != k] = np.nan          # a mask pixel whose centre ray misses the object
                nocs[f"{view}_{surface}"] = q[None]
        result = solve(correspondences(crop, nocs, 0, obs, S, use_back=True))
        assert isinstance(result, PoseSolution), result.reason
        T = np.linalg.inv(rig.T_world_left) @ spec.objects[k].T_world_object
        assert rotation_error_deg(T[:3, :3], result.R, SYMMETRIC[name]) < 1.0
        assert np.linalg.norm(result.t - T[:3, 3]) < 0.005
        assert abs(result.scale / spec.objects[k].asset.nocs_scale - 1) < 0.02


def test_a_yaw_head_estimator_turns_exact_canonical_mug_nocs_back_to_the_true_pose(tmp_path):
    """Exact view-canonical NOCS of the scene's mug (what a perfect yaw-head network predicts)
    and yaw logits peaked at the true turn give the object's pose; logits 40 deg off give a pose
    about 40 deg off (handle visible: the error counts)."""
    from perception.stereopose.crop_samples import canonical_yaw, rotate_nocs
    from perception.stereopose.estimator import NetworkPass
    from perception.stereopose.yaw import soft_targets
    from physics.transforms import rot_y

    renderer, spec, obs = masks_only_observation()
    rig = spec.rig
    k = [o.asset.category for o in spec.objects].index("mug")
    T = np.linalg.inv(rig.T_world_left) @ spec.objects[k].T_world_object
    yaw = canonical_yaw(T[:3, :3], T[:3, 3])
    R_y = rot_y(yaw)
    torch.manual_seed(0)
    est = StereoPoseEstimator(save_checkpoint(tmp_path / "yaw", StereoPoseNet(tiny_config("model.yaw_head=true"))),
                              device="cpu")
    config = est.model.config
    S = config.model.crop_size
    crop = prepare_object(obs, k + 1, "mug", config, 1.25, 256, 0)
    shape = model_points_nocs(spec.objects[k].asset)
    nocs = {"reconstruction": ((shape - 0.5) @ R_y + 0.5)[None]}
    for v, (view, T_wc) in enumerate((("left", rig.T_world_left), ("right", rig.T_world_right))):
        truth = truth_at_pixels(renderer.caster, spec.objects, rig.intrinsics.K, T_wc,
                                crop.boxes[v].to_full(crop.pixels[v], S))
        for surface in ("front", "back"):
            q = rotate_nocs(getattr(truth, surface).astype(np.float64), R_y, truth.index == k)
            q[truth.index != k] = np.nan
            nocs[f"{view}_{surface}"] = q[None]
    for offset_deg in (0.0, 40.0):
        logits = torch.log(soft_targets(torch.tensor([yaw + np.radians(offset_deg)]), 36, 1.0)).numpy()
        result = est.solve_crop(obs, NetworkPass([crop], {**nocs, "yaw_logits": logits}, {}, 0.0), 0)
        assert isinstance(result, PoseSolution), result.reason
        assert rotation_error_deg(T[:3, :3], result.R, False) == pytest.approx(offset_deg, abs=1.5)
        assert np.linalg.norm(result.t - T[:3, 3]) < 0.005
        assert result.info["yaw_deg"] == pytest.approx(np.degrees(yaw) + offset_deg, abs=1.0)
