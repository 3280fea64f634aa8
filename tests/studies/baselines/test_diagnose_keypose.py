"""KeyPose's diagnosis on the three-object test scene (exact ray-cast masks) with the shipped
checkpoint (the `scene` fixture of conftest.py), and with its keypoints replaced by the projected
truth, with and without a disparity error."""
from __future__ import annotations

import numpy as np
import pytest

from assets import CATEGORIES
from studies.baselines.diagnose_keypose import (FITS, diagnose_keypose_object, diagnose_scene, report_lines,
                                             summarize_category, true_crop_keypoints)
from perception import Observation
from perception.baselines.keypose.estimator import KeyPoseEstimator
from perception.crops import stereo_boxes


@pytest.fixture(scope="module")
def estimator():
    return KeyPoseEstimator(device="cpu")


def object_inputs(estimator, obs_dict: dict, o: dict):
    """(box_l, box_r, true crop uv (k, 2), true crop disparity (k,)) of object o as the estimator crops it."""
    obs = Observation.from_dict(obs_dict)
    slot = o["slot"]
    boxes = stereo_boxes(obs.instance_mask == slot, obs.instance_mask_right == slot, estimator.margin)
    box_l, box_r = boxes[0].as_array(), boxes[1].as_array()
    s = estimator.config.model.crop_size
    count = int(estimator.counts[CATEGORIES.index(o["category"])])
    _, uv, _ = true_crop_keypoints(o, obs.K, float(obs.baseline), box_l, box_r, s, np.zeros((count, 2)))
    _, uv, d = true_crop_keypoints(o, obs.K, float(obs.baseline), box_l, box_r, s, uv)  # in its own order
    return obs, box_l, box_r, uv, d


def test_scene_records_every_fit(estimator, scene):
    obs, info = scene
    records = diagnose_scene(estimator, obs, info, min_pixels=20)
    assert [r["slot"] for r in records] == [o["slot"] for o in info["objects"] if o["pixels"] >= 20]
    for r in records:
        assert "skipped" not in r
        assert all(name in r for name in FITS)
        # the category's mean keypoints fitted to the instance's true ones: near the true pose
        assert r["true_keypoints"]["solved"] and r["true_keypoints"]["trans_cm"] < 1.5
        assert len(r["image_error_px"]) == len(r["disparity_error_px"]) == len(r["depth_m"])
    summary = summarize_category(records)
    assert summary["objects"] == len(records)
    assert any("true_keypoints" in line for line in report_lines("all", summary))


def test_exact_keypoints_give_the_ceiling(estimator, scene):
    obs_dict, info = scene
    for o in info["objects"]:
        obs, box_l, box_r, uv, d = object_inputs(estimator, obs_dict, o)
        rec = diagnose_keypose_object(estimator, o, box_l, box_r, uv, d, obs.K, float(obs.baseline))
        assert np.allclose(rec["image_error_px"], 0, atol=1e-6)
        assert np.allclose(rec["disparity_error_px"], 0, atol=1e-6)
        for name in ("network", "true_disparity", "true_uv"):
            assert rec[name]["rot_deg"] == pytest.approx(rec["true_keypoints"]["rot_deg"], abs=1e-6)
            assert rec[name]["trans_cm"] == pytest.approx(rec["true_keypoints"]["trans_cm"], abs=1e-6)


def test_a_disparity_error_is_attributed_to_depth(estimator, scene):
    obs_dict, info = scene
    bottle = next(o for o in info["objects"] if o["category"] == "bottle")
    obs, box_l, box_r, uv, d = object_inputs(estimator, obs_dict, bottle)
    biased = d.copy()
    biased[1] += 4.0  # the top keypoint seen nearer
    rec = diagnose_keypose_object(estimator, bottle, box_l, box_r, uv, biased, obs.K, float(obs.baseline))
    scale = box_l[2] / estimator.config.model.crop_size
    assert rec["disparity_error_px"][1] == pytest.approx(4.0 * scale, rel=1e-6)
    assert np.allclose(rec["image_error_px"], 0, atol=1e-6)
    assert rec["keypoint_error_depth_cm"][1] > 0.5 and rec["keypoint_error_depth_cm"][0] < 1e-6
    assert rec["network"]["rot_deg"] > rec["true_keypoints"]["rot_deg"] + 1.0
    assert rec["true_disparity"]["rot_deg"] == pytest.approx(rec["true_keypoints"]["rot_deg"], abs=1e-6)
    assert rec["true_uv"]["rot_deg"] == pytest.approx(rec["network"]["rot_deg"], abs=1e-6)
