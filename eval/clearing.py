"""Table clearing: the env's own episode semantics, per estimator, from identical initial scenes.

Each step the estimator sees the current observation, the planner proposes grasps for every
estimated object, the best-ranked one is executed, and a held object leaves the table; the
episode ends when the table is clear or after `2 x objects` attempts. Reported per estimator:
grasp success rate over attempts and the percentage of objects cleared (VGN's two figures).
With learned masks the oracle answers for the detected objects only (`eval.bench.detections`).
"""
from __future__ import annotations

import json
from pathlib import Path

from envs.transparent_grasp_env import TransparentGraspEnv
from eval.bench.config import BenchmarkConfig, scene_id, scene_seed
from eval.bench.detections import detection_truth, slot_matches
from eval.bench.scene import make_estimators
from eval.bench.store import RecordStore
from eval.estimate_guard import run_estimator
from eval.records import drop_incomplete_tail
from eval.stats import wilson_interval
from grasping.planner import grasp_to_action, plan_grasps
from perception import Observation


def clear_table(env: TransparentGraspEnv, estimator, seed: int, timeout_s: float | None = None) -> dict:
    """One episode; returns attempts, successes, objects and cleared fraction."""
    obs, info = env.reset(seed=seed)
    n_objects = len(info["objects"])
    attempts = successes = 0
    reasons: list[str] = []
    for _ in range(2 * n_objects):
        o = Observation.from_dict(obs)
        truth = info if env.masks == "gt" else detection_truth(info, slot_matches(env.masks, o, info), o)
        outcome = run_estimator(estimator, o, truth, timeout_s)
        if outcome.call_error:  # counts as a failed attempt, never a crash
            reasons.append(f"estimator error: {outcome.call_error}")
            attempts += 1
            continue
        estimates = list(outcome.valid.values())
        grasps = [g for e in estimates for g in plan_grasps(e, o.T_world_camera, [x for x in estimates if x is not e])[:1]]
        attempts += 1
        if not grasps:
            reasons.append("no_grasp_planned")
            break
        obs, reward, terminated, truncated, info = env.step(grasp_to_action(max(grasps, key=lambda g: g.score)))
        successes += int(reward > 0)
        if reward == 0:
            reasons.append(info["grasp"]["reason"] or "unknown")
        if terminated or truncated:
            break
    cleared = successes / n_objects if n_objects else 1.0
    return {"attempts": attempts, "successes": successes, "objects": n_objects, "cleared": cleared,
            "failures": reasons}


def run_clearing(config: BenchmarkConfig, out: Path, indices: list[int]) -> list[dict]:
    """Clearing episodes for every estimator and scene, appended to out/clearing.jsonl (resumable)."""
    store = RecordStore(out, config)  # refuses a directory of a run with other options
    path = out / "clearing.jsonl"
    done = set()
    if path.exists():
        drop_incomplete_tail(path)  # a row cut short by a killed run
        done = {(r["scene"], r["estimator_spec"]) for r in map(json.loads, path.read_text().splitlines()) if r}
    env = TransparentGraspEnv(**config.env_kwargs(ground_truth_maps=True))
    try:
        for spec, estimator in make_estimators(config).items():
            for i in indices:
                if (scene_id(config, i), spec) in done:
                    continue
                row = {"scene": scene_id(config, i), "estimator": estimator.name, "estimator_spec": spec,
                       **clear_table(env, estimator, scene_seed(config, i), config.estimate_timeout_s)}
                store.write_config()
                with open(path, "a") as f:
                    f.write(json.dumps(row) + "\n")
    finally:
        env.close()
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def clearing_table(rows: list[dict]) -> str:
    """Success rate over attempts (Wilson 95 %) and percent cleared, per estimator."""
    lines = [f"{'estimator':22} {'episodes':>8} {'attempts':>8} {'success rate [95% CI]':>26} {'cleared':>8}"]
    for est in dict.fromkeys(r["estimator"] for r in rows):
        sel = [r for r in rows if r["estimator"] == est]
        a, s = sum(r["attempts"] for r in sel), sum(r["successes"] for r in sel)
        lo, hi = wilson_interval(s, a) if a else (float("nan"), float("nan"))
        cleared = 100 * sum(r["successes"] for r in sel) / max(sum(r["objects"] for r in sel), 1)
        lines.append(f"{est:22} {len(sel):8d} {a:8d} {100 * s / max(a, 1):9.1f}% [{100 * lo:5.1f}, {100 * hi:5.1f}]"
                     f"{cleared:8.1f}%")
    return "\n".join(lines)
