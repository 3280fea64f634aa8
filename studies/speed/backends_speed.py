"""Scenes per second of the benchmark's three backends: `--workers 1`, `--workers 2`, `--ray` (2 CPUs).

    python -m studies.speed.backends_speed --scenes 8 --out results/speed_backends.json

The same benchmark (the shipped estimators of `make bench`, the env's default rendering, grasps)
runs into a fresh temporary directory per backend; `--ray` starts a local Ray instance with
`ray.init(num_cpus=2)`. Each backend reports the wall time of `eval.benchmark.run` (worker start
included), its scenes per second, and whether its records equal those of `--workers 1` apart from
latencies. The V-HACD hulls are warmed before any timing. Prints a table and writes JSON with the
machine's CPU model, core count and the 1-minute load average before and after each backend
(wall time depends on the neighbours).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from assets.warm_cache import instances, warm
from common.atomic import atomic_write_text
from eval.bench.config import BenchmarkConfig
from eval.bench.environment import cpu_model, library_versions
from eval.benchmark import run
from eval.records import read_records

BENCH_ESTIMATORS = ("stereopose", "spd_completed", "sgpa_completed", "keypose", "oracle")
"""The estimators of `make bench`."""
WALL_CLOCK = ("latency_s", "scene_latency_s", "network_s", "solver_s")


def content(records: list[dict]) -> list[dict]:
    """Records without their wall-clock fields."""
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in records]


def time_backend(config: BenchmarkConfig, out: Path, backend: str) -> tuple[float, list[dict]]:
    """(wall seconds of one run, its records) with backend 'workers1', 'workers2' or 'ray2'."""
    kwargs = {"workers1": dict(workers=1), "workers2": dict(workers=2),
              "ray2": dict(workers=2, use_ray=True)}[backend]
    if backend == "ray2":
        import ray

        ray.init(num_cpus=2, include_dashboard=False)
    try:
        start = time.perf_counter()
        path = run(config, out, progress=False, **kwargs)
        return time.perf_counter() - start, read_records(path)
    finally:
        if backend == "ray2":
            import ray

            ray.shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.speed.backends_speed", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=8)
    parser.add_argument("--backends", nargs="+", default=["workers1", "workers2", "ray2"],
                        choices=["workers1", "workers2", "ray2"])
    parser.add_argument("--estimators", nargs="+", default=list(BENCH_ESTIMATORS))
    parser.add_argument("--out", type=Path, default=Path("out/speed_backends.json"))
    args = parser.parse_args(argv)
    try:
        config = BenchmarkConfig(estimators=tuple(args.estimators), scenes=args.scenes, qualitative=0)
        if "ray2" in args.backends:
            import ray  # noqa: F401  (fail before anything is timed)
    except (ValueError, ImportError) as err:
        print(f"error: {err}" + (" (pip install 'transparent-grasp[ray]')" if isinstance(err, ImportError) else ""),
              file=sys.stderr)
        return 2
    warm(instances(config.categories, config.split), workers=2)
    result = {"scenes": args.scenes, "estimators": list(args.estimators), "cpu": cpu_model(), "cpus": os.cpu_count(),
              "libraries": library_versions(("numpy", "torch", "mitsuba", "drjit", "ray")), "backends": {}}
    reference = None
    with tempfile.TemporaryDirectory() as tmp:
        for backend in args.backends:
            load_before = os.getloadavg()[0]
            seconds, records = time_backend(config, Path(tmp) / backend, backend)
            if reference is None:
                reference = content(records)
            result["backends"][backend] = {"seconds": seconds, "scenes_per_second": args.scenes / seconds,
                                           "records": len(records),
                                           "records_equal_to_first": content(records) == reference,
                                           "load_average_1min": [load_before, os.getloadavg()[0]]}
            print(f"{backend}: {seconds:.1f} s, {args.scenes / seconds:.3f} scenes/s", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    first = args.backends[0]
    for name, b in result["backends"].items():
        print(f"{name:9s} {b['scenes_per_second']:.3f} scenes/s ({b['seconds']:.1f} s)"
              f"{'' if name == first else ', records equal to ' + first + ': ' + str(b['records_equal_to_first'])}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
