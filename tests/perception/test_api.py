import numpy as np
import pytest

from perception import (
    Observation,
    PoseEstimate,
    PoseEstimator,
    list_estimators,
    make_estimator,
)
from perception.oracle import OracleEstimator
from physics.transforms import rotation_about


def _obs(h=8, w=10):
    mask = np.zeros((h, w), np.uint8)
    mask[2:4, 2:4] = 2
    return {"left_rgb": np.zeros((h, w, 3), np.uint8), "right_rgb": np.zeros((h, w, 3), np.uint8),
            "depth": np.zeros((h, w), np.float32), "instance_mask": mask, "instance_mask_right": mask,
            "category": np.array([-1, 2, -1], np.int64), "K": np.eye(3), "baseline": np.array(0.12),
            "T_world_camera": np.eye(4)}


def test_observation_checks_shapes_and_lists_slots():
    obs = Observation.from_dict(_obs())
    assert obs.slots() == [(2, "mug")] and obs.image_size == (10, 8) and obs.baseline == 0.12
    bad = _obs()
    bad["depth"] = np.zeros((8, 9), np.float32)
    with pytest.raises(ValueError, match="depth must have shape"):
        Observation.from_dict(bad)
    missing = _obs()
    del missing["K"]
    with pytest.raises(ValueError, match="lacks"):
        Observation.from_dict(missing)


def test_pose_estimate_validates_shapes_and_reports_problems():
    good = PoseEstimate(1, "cup", np.eye(3), np.zeros(3), np.ones(3))
    assert good.problems() == [] and good.T.shape == (4, 4)
    with pytest.raises(ValueError, match="unknown category"):
        PoseEstimate(1, "bowl", np.eye(3), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        PoseEstimate(1, "cup", np.eye(2), np.zeros(3), np.ones(3))
    assert "t is not finite" in PoseEstimate(1, "cup", np.eye(3), [np.nan, 0, 0], np.ones(3)).problems()
    assert "R is not a rotation" in PoseEstimate(1, "cup", 2 * np.eye(3), np.zeros(3), np.ones(3)).problems()
    assert "extents are not positive" in PoseEstimate(1, "cup", np.eye(3), np.zeros(3), -np.ones(3)).problems()


def test_registry_resolves_names_and_factory_strings_and_rejects_unknown_ones():
    assert {"oracle", "stereopose", "spd_completed", "keypose"} <= set(list_estimators())
    assert isinstance(make_estimator("oracle"), OracleEstimator)
    noisy = make_estimator("perception.oracle:OracleEstimator", rotation_noise_deg=5)
    assert noisy.name == "oracle_0mm_5deg"
    by_name = make_estimator("oracle_5mm_2.5deg", seed=1)
    assert (by_name.translation_noise_m, by_name.rotation_noise_deg, by_name.name) == (0.005, 2.5, "oracle_5mm_2.5deg")
    with pytest.raises(ValueError, match="unknown estimator 'nope'"):
        make_estimator("nope")
    with pytest.raises(ValueError, match="has no attribute"):
        make_estimator("perception.oracle:Missing")
    with pytest.raises(TypeError, match="not an estimator"):
        make_estimator("numpy:zeros", shape=3)


class _Structural:
    """An estimator by shape only: no PoseEstimator base class."""

    name = "structural"

    def estimate(self, obs):
        return []


class _Nameless(_Structural):
    name = ""


def test_registry_accepts_structural_estimators_and_rejects_nameless_ones():
    estimator = make_estimator("tests.perception.test_api:_Structural")
    assert estimator.name == "structural" and not isinstance(estimator, PoseEstimator)
    with pytest.raises(TypeError, match="non-empty string"):
        make_estimator("tests.perception.test_api:_Nameless")


def test_observation_copy_shares_no_array_and_baseline_may_have_shape_one():
    raw = _obs()
    raw["baseline"] = np.array([0.12])
    obs = Observation.from_dict(raw)
    assert obs.baseline == 0.12
    twin = obs.copy()
    twin.depth[:] = 7.0
    twin.left_rgb[:] = 1
    assert np.all(obs.depth == 0) and np.all(obs.left_rgb == 0)
    raw["baseline"] = np.array([0.1, 0.2])
    with pytest.raises(ValueError, match="baseline must hold one value"):
        Observation.from_dict(raw)


def test_oracle_noise_has_the_exact_size():
    R0 = rotation_about([0.3, 1.0, 0.2], 0.7)
    truth = {"objects": [{"slot": 2, "category": "mug", "R": R0, "t": np.array([0.0, 0.1, 0.6]),
                          "extents": np.array([0.1, 0.09, 0.07])}]}
    obs = Observation.from_dict(_obs())
    exact = OracleEstimator().estimate(obs, truth)[0]
    assert np.allclose(exact.R, R0) and exact.slot == 2
    noisy = OracleEstimator(rotation_noise_deg=5, translation_noise_m=0.01, seed=3).estimate(obs, truth)[0]
    angle = np.degrees(np.arccos((np.trace(R0 @ noisy.R.T) - 1) / 2))
    assert angle == pytest.approx(5.0, abs=1e-6)
    assert np.linalg.norm(noisy.t - truth["objects"][0]["t"]) == pytest.approx(0.01)
    with pytest.raises(ValueError, match="ground truth"):
        OracleEstimator().estimate(obs)
    assert issubclass(OracleEstimator, PoseEstimator) and OracleEstimator.uses_ground_truth


def test_oracle_noise_does_not_depend_on_call_order():
    objects = [{"slot": s, "category": "cup", "R": np.eye(3), "t": np.array([0.1 * s, 0.0, 0.6]),
                "extents": np.array([0.07, 0.1, 0.07])} for s in (1, 2)]
    obs = Observation.from_dict(_obs())
    oracle = OracleEstimator(rotation_noise_deg=5, translation_noise_m=0.01, seed=3)
    first = {e.slot: e for e in oracle.estimate(obs, objects)}
    again = {e.slot: e for e in oracle.estimate(obs, objects[::-1])}
    for slot in (1, 2):
        assert np.array_equal(first[slot].R, again[slot].R) and np.array_equal(first[slot].t, again[slot].t)
    assert not np.allclose(first[1].R, first[2].R)
