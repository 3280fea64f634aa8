"""Grasp-trial cost and outcome against the physics solver's iterations per step.

    python -m studies.speed.trial_solver [--iterations 150 100 50] [--objects 8] [--grasps 4] \
        [--out results/speed_trial_solver.json]

For each of `--objects` test instances (bottles, cups and mugs in turn), the object stands alone
on the table, turned about z; the oracle's planned grasps (the first `--grasps`) are executed from
that settled state, once per iteration count (`PhysicsConfig.solver_iterations`). Per count:
CPU seconds per grasp (settling excluded), successes, failure reasons, steps, and how many grasps
end differently from the first count (outcome, or steps: another trajectory). The benchmark's
grasp protocol was calibrated at the first count (150); another count is a protocol change, to be
re-validated by `eval.calibration`, not a free speed-up.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter
from pathlib import Path

import numpy as np

from assets import CATEGORIES, make_asset
from common.atomic import atomic_write_text
from eval.bench.environment import cpu_model
from grasping.execution import GraspExecutor
from grasping.planner import grasp_to_action, plan_grasps
from perception.api import PoseEstimate
from physics.config import PhysicsConfig
from physics.placement import Y_UP
from physics.transforms import invert, make_pose, rotation_about
from physics.world import PhysicsWorld

T_WORLD_CAMERA = make_pose(rotation_about([1, 0, 0], -2.2), [0.0, -0.5, 0.45])
"""A camera 0.5 m in front of the table, looking down at it (the grasps are planned in its frame)."""


def _standing_world(asset, yaw: float, iterations: int) -> PhysicsWorld:
    world = PhysicsWorld(PhysicsConfig(solver_iterations=iterations))
    world.reset([asset], np.random.default_rng(0))
    world.place_object(0, make_pose(rotation_about([0, 0, 1], yaw) @ Y_UP, [0.02, 0.01, 0.5 * asset.extents[1] + 0.002]))
    world.settle()
    return world


def trial_rows(iterations: int, objects: int, grasps: int) -> list[dict]:
    """One row per grasp: object, grasp index, success, reason, steps, CPU seconds."""
    rows = []
    for k in range(objects):
        category = CATEGORIES[k % len(CATEGORIES)]
        asset = make_asset(category, "test", k // len(CATEGORIES))
        yaw = 0.3 + k
        world = _standing_world(asset, yaw, iterations)
        T = invert(T_WORLD_CAMERA) @ world.object_pose(0)
        planned = plan_grasps(PoseEstimate(1, category, T[:3, :3], T[:3, 3], asset.extents), T_WORLD_CAMERA)[:grasps]
        state = world.save_state()
        for g, grasp in enumerate(planned):
            world.restore_state(state)
            start = time.process_time()
            result = GraspExecutor(world).execute(grasp_to_action(grasp))
            rows.append({"object": f"{category}-test-{k // len(CATEGORIES)}", "grasp": g, "success": result.success,
                         "reason": result.reason, "steps": result.steps, "cpu_s": time.process_time() - start})
        world.close()
    return rows


def summarize(by_count: dict[int, list[dict]]) -> dict[str, dict]:
    """Per iteration count: CPU per grasp, successes, reasons, and grasps unlike the first count's."""
    first = next(iter(by_count.values()))
    out = {}
    for count, rows in by_count.items():
        out[str(count)] = {
            "grasps": len(rows), "cpu_s_per_grasp": float(np.mean([r["cpu_s"] for r in rows])),
            "successes": sum(r["success"] for r in rows),
            "reasons": dict(Counter(r["reason"] for r in rows if r["reason"])),
            "outcome_changed": sum(a["success"] != b["success"] for a, b in zip(first, rows)),
            "trajectory_changed": sum(a["steps"] != b["steps"] or a["success"] != b["success"] for a, b in zip(first, rows)),
            "mean_steps": float(np.mean([r["steps"] for r in rows]))}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.speed.trial_solver", description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, nargs="+", default=[150, 100, 50])
    parser.add_argument("--objects", type=int, default=8)
    parser.add_argument("--grasps", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path("out/speed_trial_solver.json"))
    args = parser.parse_args(argv)
    if any(n < 1 for n in args.iterations) or args.objects < 1 or args.grasps < 1:
        parser.error("--iterations, --objects and --grasps must be >= 1")
    load_before = os.getloadavg()
    by_count = {n: trial_rows(n, args.objects, args.grasps) for n in args.iterations}
    summary = summarize(by_count)
    for count, s in summary.items():
        print(f"{count:>4} iterations: {1000 * s['cpu_s_per_grasp']:.0f} ms CPU per grasp, {s['successes']}/{s['grasps']} "
              f"succeed, {s['outcome_changed']} outcomes and {s['trajectory_changed']} trajectories unlike "
              f"{args.iterations[0]}'s, mean steps {s['mean_steps']:.0f}")
    result = {"iterations": args.iterations, "objects": args.objects, "grasps": args.grasps, "summary": summary,
              "rows": {str(n): rows for n, rows in by_count.items()}, "cpu": cpu_model(),
              "load_average_1_5_15min": {"before": list(load_before), "after": list(os.getloadavg())}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
