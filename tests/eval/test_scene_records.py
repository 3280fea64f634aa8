"""One estimator's records of one scene under learned masks: matched objects, misses
`not_detected` (a failed trial), false positives counted in AP; and the renderer's masks unchanged."""
import numpy as np
import pytest

from eval.bench.detections import detection_truth, slot_matches
from eval.bench.scene_records import estimator_records
from eval.estimate_guard import Outcome
from eval.mask_matching import match_detections
from eval.score import score
from perception import Observation, PoseEstimate

H, W = 40, 100


def truth(slot: int, category: str, x: float) -> dict:
    return {"slot": slot, "category": category, "instance": f"{category}_{slot}", "R": np.eye(3),
            "t": np.array([x, 0.0, 0.6]), "extents": np.array([0.06, 0.12, 0.06]), "handle_visible": False,
            "visible_fraction": 1.0, "pixels": 160}


def scene_masks() -> tuple[np.ndarray, np.ndarray]:
    """Ground truth: objects 1 (detected as slot 2 at IoU 0.6), 2 (left out of the evaluation, detected
    as slot 1) and 3 (never detected); detection 4 lies on no object."""
    gt, det = np.zeros((H, W), np.uint8), np.zeros((H, W), np.uint8)
    gt[0:10, 0:16] = 1
    det[0:10, 4:16] = 2
    det[20:24, 0:10] = 2
    gt[0:10, 40:50] = 2
    det[0:10, 40:50] = 1
    gt[25:35, 70:80] = 3
    det[30:38, 20:30] = 4
    return gt, det


def estimate(slot: int, category: str, x: float, score: float) -> PoseEstimate:
    return PoseEstimate(slot, category, np.eye(3), np.array([x, 0.0, 0.6]), np.array([0.06, 0.12, 0.06]), score)


def learned_records(trial=None):
    gt, det = scene_masks()
    matches = match_detections(gt, det)
    objects = [truth(1, "bottle", 0.0), truth(3, "bottle", 0.2)]          # object 2 is not evaluated
    outcome = Outcome({2: estimate(2, "bottle", 0.0, 0.5), 1: estimate(1, "bottle", 0.1, 0.7),
                       4: estimate(4, "bottle", -0.2, 0.9)}, {}, 0.03)
    return estimator_records("test-00000", "mine", "learned", objects, matches, outcome,
                             lambda slot: {"latency_s": 0.01}, trial), matches


def test_matched_missed_and_false_positive_records():
    trials = []

    def trial(slot, gt_slot, pred):
        trials.append((slot, gt_slot, pred.slot))
        return {"success": True, "reason": None, "held": gt_slot}

    records, matches = learned_records(trial)
    assert {s: (m.gt_slot, round(m.iou, 3)) for s, m in matches.items()} == {2: (1, 0.6), 1: (2, 1.0)}
    by_object = {r["object"]: r for r in records if r["gt"] is not None}
    assert set(by_object) == {1, 3}
    found = by_object[1]
    assert found["pred"]["t"] == [0.0, 0.0, 0.6] and found["detection"] == {"slot": 2, "iou": 0.6}
    assert found["masks"] == "learned" and found["grasp"]["success"]
    missed = by_object[3]
    assert missed["pred"] is None and missed["error"] == "not_detected" and missed["detection"] is None
    assert missed["grasp"] == {"success": False, "reason": "not_detected"}
    assert trials == [(2, 1, 2)]                     # no trial of an undetected object
    spurious = [r for r in records if r["gt"] is None]
    assert len(spurious) == 1 and spurious[0]["spurious_slot"] == 4 and spurious[0]["pred"]["score"] == 0.9
    assert spurious[0]["masks"] == "learned"         # slot 1 is object 2's, which is not evaluated: dropped


def test_a_false_positive_and_a_miss_cost_ap():
    records, _ = learned_records()
    ap = score(records, intervals=None).metrics["per_category"]["bottle"]["mine"]
    assert ap["n_gt"] == 2 and ap["n_pred"] == 2
    # ranked: the false positive (0.9), then object 1's exact pose (0.5): precision 1/2 at recall 1/2
    assert ap["3D50"] == pytest.approx(25.0)
    without = score([r for r in records if r["gt"] is not None], intervals=None).metrics
    assert without["per_category"]["bottle"]["mine"]["3D50"] == pytest.approx(50.0)


def test_pose_only_misses_have_no_grasp():
    records, _ = learned_records(trial=None)
    assert all(r["grasp"] is None for r in records)


def observation(mask: np.ndarray, category: list[int]) -> Observation:
    return Observation.from_dict({"left_rgb": np.zeros((H, W, 3), np.uint8), "right_rgb": np.zeros((H, W, 3), np.uint8),
                                  "depth": np.zeros((H, W), np.float32), "instance_mask": mask,
                                  "instance_mask_right": mask, "category": np.array(category + [-1] * (6 - len(category))),
                                  "K": np.eye(3), "baseline": np.array([0.12]), "T_world_camera": np.eye(4)})


def test_privileged_truth_follows_the_detections_slots_and_categories():
    gt, det = scene_masks()
    info = {"objects": [truth(1, "bottle", 0.0), truth(2, "mug", 0.1), truth(3, "cup", 0.2)],
            "gt_masks": {"instance_mask": gt, "instance_mask_right": gt}}
    obs = observation(det, [2, 0, -1, 1])            # slot 1 mug, slot 2 bottle, slot 4 cup
    matches = slot_matches("learned", obs, info)
    seen = detection_truth(info, matches, obs)["objects"]
    assert [(o["slot"], o["category"], o["instance"]) for o in seen] == [(1, "mug", "mug_2"), (2, "bottle", "bottle_1")]
    assert slot_matches("gt", obs, info).keys() == {1, 2, 3}
    with pytest.raises(ValueError, match="gt_masks"):
        slot_matches("learned", obs, {"objects": info["objects"]})


def test_the_renderers_masks_keep_every_slot_its_own():
    gt, _ = scene_masks()
    info = {"objects": [truth(1, "bottle", 0.0), truth(3, "bottle", 0.2)]}
    outcome = Outcome({1: estimate(1, "bottle", 0.0, 0.5), 5: estimate(5, "bottle", 0.3, 0.4)}, {3: "no estimate"}, 0.02)
    records = estimator_records("test-00000", "mine", "gt", info["objects"], slot_matches("gt", observation(gt, [0, -1, 0]), info),
                                outcome, lambda slot: {"latency_s": 0.01})
    assert [(r["object"], r["pred"] is not None, r.get("error"), r["masks"]) for r in records] == \
        [(1, True, None, "gt"), (3, False, "no estimate", "gt"), (None, True, None, "gt")]
    assert "detection" not in records[0] and records[2]["spurious_slot"] == 5
