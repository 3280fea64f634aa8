"""The records of one estimator on one scene (docs/design.md §records), from its checked outcome
and which ground-truth object each observed slot is (`eval.bench.detections`)."""
from __future__ import annotations

from typing import Callable

from eval.bench.detections import NOT_DETECTED, detection_fields
from eval.estimate_guard import Outcome
from eval.mask_matching import Match
from eval.records import make_record
from perception import PoseEstimate

Timing = Callable[[int], dict]
"""slot -> {latency_s[, network_s, solver_s]} (`eval.bench.scene.object_timings`)."""
Trial = Callable[[int, int, "PoseEstimate | None"], dict]
"""(observed slot, its object's gt slot, the estimate or None) -> the grasp trial's dict."""


def gt_fields(obj: dict) -> dict:
    """A record's `gt` from one of the env's `info["objects"]`."""
    return {"R": obj["R"], "t": obj["t"], "extents": obj["extents"], "handle_visible": bool(obj["handle_visible"])}


def pred_fields(e: PoseEstimate) -> dict:
    """A record's `pred` from an estimate (its category included)."""
    return {"R": e.R, "t": e.t, "extents": e.extents, "score": e.score, "category": e.category}


def estimator_records(scene: str, estimator: str, masks: str, evaluated: list[dict], matches: dict[int, Match],
                      outcome: Outcome, timing: Timing, trial: Trial | None = None) -> list[dict]:
    """One record per evaluated object (the estimate of the slot matched to it, or a miss with the
    estimator's error, or with `not_detected` when no slot is that object), then one per estimate of
    a slot that is no object's (a false positive, `gt` null). Estimates of slots matched to objects
    left out of the evaluation are dropped. `trial` tries a detected object's grasp (None: pose
    only); an undetected object is the failed trial {"success": False, "reason": "not_detected"}."""
    observed = {m.gt_slot: slot for slot, m in matches.items()}
    valid, errors = outcome.valid, outcome.errors
    records = []
    for o in evaluated:
        slot = observed.get(o["slot"])
        fields = dict(instance=o["instance"], visible_fraction=o["visible_fraction"],
                      **detection_fields(masks, slot, matches.get(slot)))
        if slot is None:
            grasp = {"success": False, "reason": NOT_DETECTED} if trial else None
            records.append(make_record(scene, estimator, o["category"], o["slot"], gt_fields(o), None, grasp, None,
                                       scene_latency_s=outcome.latency_s, error=NOT_DETECTED, **fields))
            continue
        pred = valid.get(slot)
        grasp = trial(slot, o["slot"], pred) if trial else None
        extra = {"error": errors[slot]} if pred is None and slot in errors else {}
        times = timing(slot)
        records.append(make_record(scene, estimator, o["category"], o["slot"], gt_fields(o),
                                   pred_fields(pred) if pred else None, grasp, times.pop("latency_s"),
                                   scene_latency_s=outcome.latency_s, **fields, **times, **extra))
    for slot, pred in valid.items():
        if slot not in matches:
            records.append(make_record(scene, estimator, pred.category, None, None, pred_fields(pred), None,
                                       timing(slot)["latency_s"], spurious_slot=slot,
                                       **detection_fields(masks, slot, None)))
    return records
