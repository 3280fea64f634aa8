"""Which ground-truth object each observed slot is, for the renderer's masks and for learned ones
(docs/benchmark.md §masks).

    matches = slot_matches("learned", obs, info)      # {observed slot: Match(gt slot, iou)}
    truth = detection_truth(info, matches, obs)       # info as a privileged estimator sees it

With the renderer's masks (`"gt"`) every object's slot is its own. With learned masks, slots are
the segmenter's, matched to the ground truth by left-view mask IoU (`eval.mask_matching`).
"""
from __future__ import annotations

import numpy as np

from assets import CATEGORIES
from eval.mask_matching import Match, match_detections
from perception import Observation

NOT_DETECTED = "not_detected"
"""The miss and failed-trial reason of an object that no learned detection matched."""


def truth_masks(obs: Observation, info: dict) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) (H, W) uint8 ground-truth masks in the slots of `info["objects"]`: the env's
    `info["gt_masks"]`, or the observation's own masks where the source has no such entry (a recorded
    dataset, whose masks are its ground truth)."""
    masks = info.get("gt_masks")
    if masks is None:
        return obs.instance_mask, obs.instance_mask_right
    return masks["instance_mask"], masks["instance_mask_right"]


def slot_matches(masks: str, obs: Observation, info: dict) -> dict[int, Match]:
    """{observed slot: Match(gt slot, iou)}: the identity over `info["objects"]` for the renderer's
    masks; one-to-one left-view mask IoU matches (>= `eval.mask_matching.MATCH_IOU`) for learned ones."""
    if masks == "gt":
        return {int(o["slot"]): Match(int(o["slot"]), 1.0) for o in info["objects"]}
    if "gt_masks" not in info:
        raise ValueError("masks='learned' needs the env's info['gt_masks'] to match detections to objects")
    return match_detections(info["gt_masks"]["instance_mask"], obs.instance_mask)


def detection_truth(info: dict, matches: dict[int, Match], obs: Observation) -> dict:
    """`info` with `objects` = the matched objects only, each under its observed slot and observed
    category: the ground truth a privileged estimator (the oracle) is handed with learned masks, so
    it answers for the detections every estimator sees, not for objects the detector missed."""
    by_slot = {int(o["slot"]): o for o in info["objects"]}
    objects = []
    for slot, match in sorted(matches.items()):
        objects.append({**by_slot[match.gt_slot], "slot": slot, "category": CATEGORIES[int(obs.category[slot - 1])]})
    return {**info, "objects": objects}


def detection_fields(masks: str, slot: int | None, match: Match | None) -> dict:
    """The record keys naming the mask source and, for learned masks, the detection a record is
    about: `detection` = {slot, iou} or None (not detected)."""
    if masks == "gt":
        return {"masks": masks}
    return {"masks": masks, "detection": None if match is None else {"slot": slot, "iou": round(match.iou, 6)}}
