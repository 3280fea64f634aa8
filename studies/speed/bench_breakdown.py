"""Where a `make bench` scene's time goes: the env's reset stages, each estimator, the grasp trials.

    python -m studies.speed.bench_breakdown --scenes 8 --out results/speed_bench_breakdown.json

Runs the benchmark's own `SceneRunner` on scenes 1..`--scenes` of `make bench`'s configuration
(its estimators, split, seed and rendering; scene 0 warms up, untimed) in this one process, at
the torch and Dr.Jit threads one benchmark worker has (`--threads`), and times every call:
`env.reset` (with the env's own per-stage `timings`), each estimator's `estimate`, and every
`env.trial`. Writes the per-scene sums, their means, each part's share of the scene time, and
the projection to `--objects` objects at `--workers` workers (seconds per object / workers).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from common.workers import default_threads, limit_threads
from eval.bench.config import BenchmarkConfig
from eval.bench.scene import SceneRunner

BENCH_ESTIMATORS = ("stereopose", "stereopose_refined", "spd_completed", "sgpa_completed", "keypose", "oracle")
"""The Makefile's `make bench` estimators."""


def timed(clock: dict[str, float], key: str, function):
    """`function`, adding its wall time to `clock[key]` on every call."""
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            clock[key] += time.perf_counter() - start
    return wrapper


def breakdown(config: BenchmarkConfig, scenes: int) -> dict:
    """Per-scene seconds of reset stages, estimators and trials over the first `scenes` scenes."""
    runner = SceneRunner(config)
    rows = []
    try:
        runner.run(0)  # warm-up: imports, checkpoints, first kernels; not timed
        for index in range(1, scenes + 1):
            clock: dict[str, float] = defaultdict(float)
            runner.env.reset = timed(clock, "reset", type(runner.env).reset.__get__(runner.env))
            runner.env.trial = timed(clock, "grasp_trials", type(runner.env).trial.__get__(runner.env))
            for estimator in runner.estimators.values():
                estimator.estimate = timed(clock, f"estimate:{estimator.name}", type(estimator).estimate.__get__(estimator))
            start = time.perf_counter()
            result = runner.run(index)
            total = time.perf_counter() - start
            stages = {f"reset:{k}": float(v) for k, v in runner.env.timings.items()
                      if k != "grasp"}  # "grasp": the last trial alone, counted in grasp_trials
            rows.append({"scene": result.scene, "objects": result.evaluated, "total_s": total, **clock, **stages,
                         "other_s": total - sum(clock.values())})
    finally:
        runner.close()
    return {"scenes": rows}


def summarise(rows: list[dict], objects: int, workers: int) -> dict:
    """Mean seconds per scene of each part, its share, and the projected wall time."""
    keys = sorted({k for r in rows for k in r if k not in ("scene", "objects")})
    mean = {k: float(np.mean([r.get(k, 0.0) for r in rows])) for k in keys}
    per_object = float(np.sum([r["total_s"] for r in rows]) / max(1, sum(r["objects"] for r in rows)))
    scene_parts = [k for k in keys if not k.startswith("reset:") and k != "total_s"]
    return {"mean_s_per_scene": mean,
            "share_of_scene": {k: mean[k] / mean["total_s"] for k in scene_parts},
            "objects_per_scene": float(np.mean([r["objects"] for r in rows])),
            "s_per_object_one_worker": per_object,
            "projected_wall_s": {"objects": objects, "workers": workers, "seconds": per_object * objects / workers}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.speed.bench_breakdown", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=8)
    parser.add_argument("--objects", type=int, default=400, help="make bench's object count, for the projection")
    parser.add_argument("--workers", type=int, default=2, help="make bench's workers, for the projection")
    parser.add_argument("--out", type=Path, default=None, help="JSON file to write")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch / Dr.Jit threads (default: what one of --workers workers gets)")
    args = parser.parse_args(argv)
    if args.scenes < 1:
        parser.error("--scenes must be >= 1")
    threads = args.threads or default_threads(args.workers)
    limit_threads(threads, ("torch", "drjit"))
    config = BenchmarkConfig(estimators=BENCH_ESTIMATORS, split="test", scenes=args.scenes + 1, qualitative=0)
    figures = breakdown(config, args.scenes)
    figures["summary"] = summarise(figures["scenes"], args.objects, args.workers)
    figures["machine"] = {"cpus": os.cpu_count(), "threads": threads, "cpu": platform.processor() or platform.machine(),
                          "load_average_1min": os.getloadavg()[0]}
    s = figures["summary"]
    for key, share in sorted(s["share_of_scene"].items(), key=lambda kv: -kv[1]):
        print(f"{key:32s} {s['mean_s_per_scene'][key]:7.3f} s/scene  {100 * share:5.1f} %")
    for key in sorted(k for k in s["mean_s_per_scene"] if k.startswith("reset:")):
        print(f"  {key:30s} {s['mean_s_per_scene'][key]:7.3f} s/scene")
    p = s["projected_wall_s"]
    print(f"{s['s_per_object_one_worker']:.2f} s per object on one worker: {p['objects']} objects at "
          f"{p['workers']} workers ~ {p['seconds'] / 60:.1f} min")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(figures, indent=1) + "\n")
        print(f"wrote {args.out}")
    return figures


if __name__ == "__main__":
    main()
