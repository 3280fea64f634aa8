"""One benchmark scene: one reset and one render, every estimator on that observation, every
estimator's best grasp of every object tried from the same saved physics state. With learned
masks, each observed slot is matched to its object by mask IoU first (`eval.bench.detections`).

A trial is a pure function of the scene's saved state and the action (the world is rebuilt
bit-exactly before each, `PhysicsWorld.restore_state`), so an action already tried in the scene
(two estimators with identical poses, as stereopose and stereopose_refined on cups and mugs) reuses
that trial's outcome instead of simulating it again."""
from __future__ import annotations

import contextlib
import sys
from dataclasses import dataclass

import numpy as np

from common.workers import note
from envs.transparent_grasp_env import TransparentGraspEnv
from eval.bench.config import BenchmarkConfig, scene_id, scene_seed
from eval.bench.detections import detection_truth, slot_matches, truth_masks
from eval.bench.scene_records import estimator_records, pred_fields
from eval.datasets import open_dataset
from grasping.planner import grasp_to_action, plan_grasps
from eval.estimate_guard import Outcome, run_estimator
from perception import EstimatorLike, Observation, PoseEstimate, make_estimator


@dataclass
class SceneResult:
    scene: str
    records: list[dict]
    qualitative: dict | None = None
    """Images and poses for a qualitative sheet (first scenes only)."""
    evaluated: int = 0
    """Ground-truth objects evaluated in the scene (what `--objects` counts)."""


def object_timings(estimator, outcome: Outcome, asked: int):
    """slot -> {latency_s[, network_s, solver_s]}: the call's time shared over the `asked` slots,
    or, for an estimator that reports them (`last_report` with `network_s_per_object` and
    `solver_s` by slot, as StereoPose), its network share plus that object's own solve."""
    report = getattr(estimator, "last_report", None) if outcome.call_error is None else None
    share = outcome.latency_s / max(asked, 1)
    if not isinstance(report, dict) or "network_s_per_object" not in report:
        return lambda slot: {"latency_s": share}
    network, solver = float(report["network_s_per_object"]), report.get("solver_s", {})

    def timing(slot: int) -> dict:
        solve = float(solver.get(slot, 0.0))
        return {"latency_s": network + solve, "network_s": network, "solver_s": solve}
    return timing


def make_estimators(config: BenchmarkConfig) -> dict[str, EstimatorLike]:
    """One instance of every estimator of `config`, by spec; ValueError when two share a name
    (their records could not be told apart)."""
    estimators = {spec: make_estimator(spec, **config.estimator_kwargs.get(spec, {})) for spec in config.estimators}
    seen: dict[str, str] = {}
    for spec, estimator in estimators.items():
        if estimator.name in seen:
            raise ValueError(f"estimators {seen[estimator.name]!r} and {spec!r} are both named {estimator.name!r}; "
                             "records are keyed by name, so give each a distinct one")
        seen[estimator.name] = spec
    return estimators


@contextlib.contextmanager
def torch_threads(threads: int):
    """Run torch at `threads` intra-op threads (when torch is loaded), then restore the count.

    Every worker layout then computes estimates with the same thread count, so records do not
    depend on --workers or --ray (a reduction split over other threads rounds differently)."""
    torch = sys.modules.get("torch")
    if torch is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


class SceneRunner:
    """Owns one env (or the run's dataset) and one instance of every estimator (one per worker process)."""

    def __init__(self, config: BenchmarkConfig):
        self.config = config
        self.estimators = make_estimators(config)
        privileged = any(getattr(e, "uses_ground_truth", False) for e in self.estimators.values())
        self.dataset = open_dataset(config.dataset, config.categories) if config.dataset else None
        self.env = None if self.dataset is not None else \
            TransparentGraspEnv(**config.env_kwargs(ground_truth_maps=privileged))

    def close(self) -> None:
        if self.env is not None:
            self.env.close()

    def run(self, index: int, crashed: dict[str, str] | None = None) -> SceneResult:
        """Scene `index`. `crashed`: estimator name -> error text for estimators that crashed their
        process on this scene: they are not called again, and each of their objects is a miss with
        that text. In a worker process the estimator being called is the worker's `note`."""
        c, crashed = self.config, crashed or {}
        name = scene_id(c, index)
        if self.dataset is not None:
            obs_dict, info = self.dataset.read(index)
        else:
            with torch_threads(c.estimator_threads) if c.masks == "learned" else contextlib.nullcontext():
                obs_dict, info = self.env.reset(seed=scene_seed(c, index))  # learned masks: the segmenter runs here
        obs = Observation.from_dict(obs_dict)
        matches = slot_matches(c.masks, obs, info)  # observed slot -> the object it is
        right_pixels = {s: int(n) for s, n in zip(*np.unique(truth_masks(obs, info)[1], return_counts=True))}
        evaluated = [o for o in info["objects"]
                     if o["pixels"] >= c.min_visible_pixels and right_pixels.get(o["slot"], 0) >= c.min_visible_pixels]
        truth = info if c.masks == "gt" else detection_truth(info, matches, obs)
        records, poses, tried = [], {}, {}
        for spec, estimator in self.estimators.items():
            if estimator.name in crashed:
                message = crashed[estimator.name]
                outcome = Outcome({}, {o["slot"]: message for o in truth["objects"]}, 0.0, message)
            else:
                note(estimator.name)
                with torch_threads(c.estimator_threads):
                    outcome = run_estimator(estimator, obs, truth, c.estimate_timeout_s)
                note(None)
            poses[estimator.name] = valid = outcome.valid
            trial = (lambda slot, gt_slot, pred: self._grasp(obs, slot, gt_slot, pred, valid, tried)) if c.grasp else None
            records += estimator_records(name, estimator.name, c.masks, evaluated, matches, outcome,
                                         object_timings(estimator, outcome, len(obs.slots())), trial)
        qualitative = None
        if index < c.qualitative:
            qualitative = {"scene": name, "left_rgb": obs.left_rgb, "depth": obs.depth, "K": obs.K,
                           "truth": evaluated, "poses": {n: {s: pred_fields(e) for s, e in v.items()} for n, v in poses.items()},
                           "extras": {n: {s: e.extras for s, e in v.items()} for n, v in poses.items()}}
        return SceneResult(name, records, qualitative, len(evaluated))

    def _grasp(self, obs: Observation, slot: int, gt_slot: int, pred: PoseEstimate | None, valid: dict,
               tried: dict[bytes, dict]) -> dict:
        """The trial of the best planned grasp of observed `slot` (the object of `gt_slot`) from this
        estimator's poses; it succeeds only when that object is held. `tried`: the scene's trial
        outcomes by action bytes, read and extended here."""
        if pred is None:
            return {"success": False, "reason": "no_estimate"}
        others = [e for s, e in valid.items() if s != slot]
        grasps = plan_grasps(pred, obs.T_world_camera, others)
        if not grasps:
            return {"success": False, "reason": "no_grasp_planned"}
        action = grasp_to_action(grasps[0])
        key = action.tobytes()
        if key not in tried:
            tried[key] = self.env.trial(action)
        outcome = tried[key]
        held = outcome["slot"]
        reason = outcome["reason"] if not outcome["success"] else (None if held == gt_slot else "wrong_object")
        return {"success": bool(outcome["success"] and held == gt_slot), "reason": reason, "held": held,
                "kind": grasps[0].kind, "phase": outcome["phase"]}
