"""One benchmark scene: one reset and one render, every estimator on that observation, every
estimator's best grasp of every object tried from the same saved physics state."""
from __future__ import annotations

import contextlib
import sys
from dataclasses import dataclass

import numpy as np

from common.workers import note
from envs.transparent_grasp_env import TransparentGraspEnv
from eval.bench.config import BenchmarkConfig, scene_id, scene_seed
from eval.datasets import open_dataset
from eval.records import make_record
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


def _gt(obj: dict) -> dict:
    return {"R": obj["R"], "t": obj["t"], "extents": obj["extents"], "handle_visible": bool(obj["handle_visible"])}


def _pred(e: PoseEstimate) -> dict:
    return {"R": e.R, "t": e.t, "extents": e.extents, "score": e.score, "category": e.category}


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
            obs_dict, info = self.env.reset(seed=scene_seed(c, index))
        obs = Observation.from_dict(obs_dict)
        right_pixels = {s: int(n) for s, n in zip(*np.unique(obs.instance_mask_right, return_counts=True))}
        evaluated = [o for o in info["objects"]
                     if o["pixels"] >= c.min_visible_pixels and right_pixels.get(o["slot"], 0) >= c.min_visible_pixels]
        ignored = {o["slot"] for o in info["objects"]} - {o["slot"] for o in evaluated}
        records, poses = [], {}
        for spec, estimator in self.estimators.items():
            if estimator.name in crashed:
                message = crashed[estimator.name]
                outcome = Outcome({}, {o["slot"]: message for o in info["objects"]}, 0.0, message)
            else:
                note(estimator.name)
                with torch_threads(c.estimator_threads):
                    outcome = run_estimator(estimator, obs, info, c.estimate_timeout_s)
                note(None)
            valid, errors, latency = outcome.valid, outcome.errors, outcome.latency_s
            timing = object_timings(estimator, outcome, len(obs.slots()))
            poses[estimator.name] = valid
            for o in evaluated:
                pred = valid.get(o["slot"])
                grasp = self._grasp(obs, o["slot"], pred, valid) if c.grasp else None
                extra = {"error": errors[o["slot"]]} if pred is None and o["slot"] in errors else {}
                times = timing(o["slot"])
                records.append(make_record(name, estimator.name, o["category"], o["slot"], _gt(o),
                                           _pred(pred) if pred else None, grasp, times.pop("latency_s"),
                                           instance=o["instance"], visible_fraction=o["visible_fraction"],
                                           scene_latency_s=latency, **times, **extra))
            for slot, pred in valid.items():
                if slot not in {o["slot"] for o in evaluated} and slot not in ignored:
                    records.append(make_record(name, estimator.name, pred.category, None, None, _pred(pred),
                                               None, timing(slot)["latency_s"], spurious_slot=slot))
        qualitative = None
        if index < c.qualitative:
            qualitative = {"scene": name, "left_rgb": obs.left_rgb, "depth": obs.depth, "K": obs.K,
                           "truth": evaluated, "poses": {n: {s: _pred(e) for s, e in v.items()} for n, v in poses.items()},
                           "extras": {n: {s: e.extras for s, e in v.items()} for n, v in poses.items()}}
        return SceneResult(name, records, qualitative, len(evaluated))

    def _grasp(self, obs: Observation, slot: int, pred: PoseEstimate | None, valid: dict) -> dict:
        """The trial of the best planned grasp of `slot` from this estimator's poses."""
        if pred is None:
            return {"success": False, "reason": "no_estimate"}
        others = [e for s, e in valid.items() if s != slot]
        grasps = plan_grasps(pred, obs.T_world_camera, others)
        if not grasps:
            return {"success": False, "reason": "no_grasp_planned"}
        outcome = self.env.trial(grasp_to_action(grasps[0]))
        held = outcome["slot"]
        reason = outcome["reason"] if not outcome["success"] else (None if held == slot else "wrong_object")
        return {"success": bool(outcome["success"] and held == slot), "reason": reason, "held": held,
                "kind": grasps[0].kind, "phase": outcome["phase"]}
