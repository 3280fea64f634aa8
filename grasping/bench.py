"""Benchmark: wall time of reset + settling, grasp planning and one grasp attempt.

    python -m grasping.bench --scenes 30 --out out/bench_grasping

Scenes of 3-5 random test-split objects (V-HACD cache warmed first, so cold decompositions are not
timed); per scene one oracle-planned grasp of the first object is attempted as a trial (save,
execute, restore). Prints mean / median / 90th percentile / max and writes `bench.json`.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from assets import CATEGORIES, DEFAULT_COUNTS, collision_mesh, make_asset
from envs.physics import PhysicsWorld
from grasping.execution import GraspExecutor
from grasping.planner import grasp_to_action, plan_grasps
from grasping.trials import TrialSceneConfig, ground_truth, sample_assets, sample_camera
from perception.oracle import OracleEstimator


def _stats(values: list[float]) -> dict:
    v = np.asarray(values, float)
    if v.size == 0:
        return {"n": 0}
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(np.median(v)),
            "p90": float(np.percentile(v, 90)), "max": float(v.max())}


def run(scenes: int, seed: int) -> dict:
    """Timings (s) of `scenes` resets, plans and grasp trials."""
    split = "test"
    for category in CATEGORIES:                     # warm the V-HACD cache: not part of the timing
        for index in range(DEFAULT_COUNTS[split]):
            collision_mesh(make_asset(category, split, index))
    config = TrialSceneConfig(split=split)
    resets, plans, attempts, steps, objects = [], [], [], [], []
    world = PhysicsWorld()
    executor = GraspExecutor(world)
    rng = np.random.default_rng(seed)
    world.reset(sample_assets("cup", rng, config), rng)   # first reset loads meshes and mass properties
    try:
        for k in range(scenes):
            category = CATEGORIES[k % len(CATEGORIES)]
            assets = sample_assets(category, rng, config)
            for asset in assets:
                collision_mesh(asset)
            start = time.perf_counter()
            world.reset(assets, rng)
            resets.append(time.perf_counter() - start)
            objects.append(len(assets))
            T_wc = sample_camera(rng, config)
            estimates = OracleEstimator().estimate(None, ground_truth(world, T_wc))
            start = time.perf_counter()
            grasps = plan_grasps(estimates[0], T_wc, estimates[1:])
            plans.append(time.perf_counter() - start)
            if grasps:
                start = time.perf_counter()
                result = executor.trial(grasp_to_action(grasps[0]))
                attempts.append(time.perf_counter() - start)
                steps.append(result.steps)
    finally:
        world.close()
    return {"reset_and_settle_s": _stats(resets), "plan_s": _stats(plans), "grasp_attempt_s": _stats(attempts),
            "grasp_steps": _stats(steps), "objects_per_scene": _stats(objects),
            "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m grasping.bench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="directory for bench.json")
    args = parser.parse_args(argv)
    if args.scenes < 1:
        parser.error("--scenes must be >= 1")
    figures = run(args.scenes, args.seed)
    for key in ("reset_and_settle_s", "plan_s", "grasp_attempt_s"):
        s = figures[key]
        print(f"{key:20s} n={s['n']:3d}  mean {s['mean']:.3f}  median {s['median']:.3f}  "
              f"p90 {s['p90']:.3f}  max {s['max']:.3f}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench.json").write_text(json.dumps(figures, indent=1))
        print(f"wrote {args.out / 'bench.json'}")
    return figures


if __name__ == "__main__":
    main()
