"""Speed timer: wall time of reset + settling, grasp planning and one grasp trial.

    python -m studies.speed.grasping_speed --scenes 30 --out out/speed_grasping

Test-split scenes of the env (tiny images, no depth sensor: only the physics is timed; the V-HACD
cache is warmed first, so cold decompositions are not timed). Per scene one oracle-planned grasp
of the first object is tried (save, execute, restore). Prints mean / median / 90th percentile /
max and writes `speed_grasping.json`.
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
from common.atomic import atomic_write_text
from envs.transparent_grasp_env import TransparentGraspEnv
from grasping.planner import grasp_to_action, plan_grasps
from perception import Observation
from perception.oracle import OracleEstimator


def _stats(values: list[float]) -> dict:
    v = np.asarray(values, float)
    if v.size == 0:
        return {"n": 0}
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(np.median(v)),
            "p90": float(np.percentile(v, 90)), "max": float(v.max())}


def run(scenes: int, seed: int) -> dict:
    """Timings (s) of `scenes` resets (physics only), plans and grasp trials."""
    for category in CATEGORIES:  # warm the V-HACD cache: not part of the timing
        for index in range(DEFAULT_COUNTS["test"]):
            collision_mesh(make_asset(category, "test", index))
    resets, plans, trials, steps, objects = [], [], [], [], []
    env = TransparentGraspEnv(split="test", num_objects=(3, 5), image_size=(64, 48), spp=1, depth_sensor="none",
                              denoise=False)
    oracle = OracleEstimator()
    try:
        for k in range(scenes):
            obs, info = env.reset(seed=seed + k)
            resets.append(env.timings["physics_reset"])
            objects.append(len(info["objects"]))
            estimates = oracle.estimate(Observation.from_dict(obs), info)
            start = time.perf_counter()
            grasps = plan_grasps(estimates[0], obs["T_world_camera"], estimates[1:])
            plans.append(time.perf_counter() - start)
            if grasps:
                start = time.perf_counter()
                outcome = env.trial(grasp_to_action(grasps[0]))
                trials.append(time.perf_counter() - start)
                steps.append(outcome["steps"])
    finally:
        env.close()
    return {"reset_and_settle_s": _stats(resets), "plan_s": _stats(plans), "grasp_trial_s": _stats(trials),
            "grasp_steps": _stats(steps), "objects_per_scene": _stats(objects),
            "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.speed.grasping_speed", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="directory for speed_grasping.json")
    args = parser.parse_args(argv)
    if args.scenes < 1:
        parser.error("--scenes must be >= 1")
    figures = run(args.scenes, args.seed)
    for key in ("reset_and_settle_s", "plan_s", "grasp_trial_s"):
        s = figures[key]
        print(f"{key:20s} n={s['n']:3d}  mean {s['mean']:.3f}  median {s['median']:.3f}  "
              f"p90 {s['p90']:.3f}  max {s['max']:.3f}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "speed_grasping.json", json.dumps(figures, indent=1))
        print(f"wrote {args.out / 'speed_grasping.json'}")
    return figures


if __name__ == "__main__":
    main()
