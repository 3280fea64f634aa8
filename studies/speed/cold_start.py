"""A fresh machine's first benchmark against a warm one: `python -m studies.speed.cold_start`.

    python -m studies.speed.cold_start --scenes 3 --repeats 2 --out results/speed_cold_start.json

Runs `make bench`'s command (`python -m eval.benchmark`, the shipped estimators, `--workers 2`)
on `--scenes` test scenes, each run in its own process and output directory. A cold run gets an
empty `TGRASP_CACHE_DIR` (V-HACD hulls, the render backend's probe) and, with `--fresh-home`,
an empty HOME as well (Dr.Jit's kernel cache, matplotlib's font cache: all a new user's caches);
a warm run reuses the caches of the run before it. Cold and warm runs alternate after one
warm-up, so both see the same load. Prints each run's wall time and the ratio of the median cold
to the median warm run (goal: at most 1.25), and writes them as JSON with the load average.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from eval.bench.environment import cpu_model

ESTIMATORS = ("stereopose", "spd_completed", "sgpa_completed", "keypose", "oracle")
"""The estimators of `make bench`."""


def bench_seconds(scenes: int, workers: int, out: Path, env: dict) -> float:
    """Wall seconds of one benchmark process (import, checkpoints, hulls, scenes, scoring)."""
    command = [sys.executable, "-m", "eval.benchmark", "--estimators", *ESTIMATORS, "--split", "test",
               "--scenes", str(scenes), "--workers", str(workers), "--qualitative", "0", "--out", str(out)]
    start = time.perf_counter()
    result = subprocess.run(command, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if result.returncode != 0:
        raise RuntimeError(f"benchmark failed ({result.returncode}): {result.stderr[-1500:]}")
    return seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.speed.cold_start", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2, help="cold and warm runs each")
    parser.add_argument("--fresh-home", action="store_true", help="cold runs also get an empty HOME")
    parser.add_argument("--out", type=Path, default=Path("out/speed_cold_start.json"))
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.repeats < 1:
        print("error: --scenes and --repeats must be >= 1", file=sys.stderr)
        return 2
    runs: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        warm_env = dict(os.environ, TGRASP_CACHE_DIR=str(root / "warm_cache"))
        bench_seconds(args.scenes, args.workers, root / "warmup", warm_env)  # fills the warm caches
        for k in range(args.repeats):
            cold_env = dict(os.environ, TGRASP_CACHE_DIR=str(root / f"cold_cache_{k}"))
            if args.fresh_home:
                (root / f"home_{k}").mkdir()
                cold_env["HOME"] = str(root / f"home_{k}")
            for kind, env in (("cold", cold_env), ("warm", warm_env)):
                seconds = bench_seconds(args.scenes, args.workers, root / f"{kind}_{k}", env)
                runs.append({"kind": kind, "seconds": seconds, "load_average_1min": os.getloadavg()[0]})
                print(f"{kind}: {seconds:.1f} s", flush=True)
    cold = float(np.median([r["seconds"] for r in runs if r["kind"] == "cold"]))
    warm = float(np.median([r["seconds"] for r in runs if r["kind"] == "warm"]))
    result = {"scenes": args.scenes, "workers": args.workers, "fresh_home": args.fresh_home, "cpu": cpu_model(),
              "cpus": os.cpu_count(), "runs": runs, "median_cold_s": cold, "median_warm_s": warm,
              "cold_over_warm": cold / warm, "goal": 1.25}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    print(f"median cold {cold:.1f} s, warm {warm:.1f} s: {cold / warm:.2f}x (goal <= 1.25); wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
