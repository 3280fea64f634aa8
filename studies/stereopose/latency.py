"""Per-object latency of StereoPose estimators on cached validation scenes: the benchmark's
`latency_s` field (the object's share of the batched network pass plus its solve).

    python -m studies.stereopose.latency --estimators stereopose stereopose_refined --scenes 8 \
        [--threads 1] [--kind mixed] [--json results/stereopose_validation_axis_extents_mixed/latency.json]

Scenes are validation scenes of train instances (`scene_cache.VALIDATION_SEED`, rendered as the
shipped checkpoint was trained; cached, rendered here when missing), --kind as the validation
commands' --scenes. Each observation is estimated once as a warm-up, then once measured; printed
and written as JSON (medians, mean and max in ms, with the load average before and after).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from studies.scene_cache import SCENE_KINDS


def measure(specs: list[str], scenes: int, kind: str) -> dict:
    """{spec: {objects, latency / network / solver ms medians, latency mean and max}} over `scenes` scenes."""
    from perception import Observation, make_estimator
    from perception.stereopose.estimator import DEFAULT_CHECKPOINT
    from studies.scene_cache import VALIDATION_SEED, SceneCache, SceneSource, render_choice, scene_categories

    spp, render = render_choice(DEFAULT_CHECKPOINT, None, [], True)
    cache = SceneCache(SceneSource("train", scene_categories(kind, "mug"), VALIDATION_SEED, (640, 480), spp,
                                   ground_truth_maps=True, render=render))
    out: dict = {}
    try:
        observations = [Observation.from_dict(cache.scene(i)[0]) for i in range(scenes)]
    finally:
        cache.close()
    for spec in specs:
        estimator = make_estimator(spec, device="cpu")
        rows = []
        for obs in observations:
            estimator.estimate(obs)  # warm-up
            rows += [(e.extras["latency_s"], e.extras["network_s"], e.extras["solver_s"]) for e in estimator.estimate(obs)]
        ms = 1000 * np.array(rows, float).reshape(-1, 3)
        out[spec] = {"objects": len(ms), "latency_ms_median": float(np.median(ms[:, 0])),
                     "latency_ms_mean": float(ms[:, 0].mean()), "latency_ms_max": float(ms[:, 0].max()),
                     "network_ms_median": float(np.median(ms[:, 1])), "solver_ms_median": float(np.median(ms[:, 2]))}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.stereopose.latency", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--estimators", nargs="+", default=["stereopose", "stereopose_refined"])
    parser.add_argument("--scenes", type=int, default=8)
    parser.add_argument("--kind", default="mixed", choices=SCENE_KINDS)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the benchmark's estimator_threads)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.threads < 1:
        parser.error("--scenes and --threads must be >= 1")
    import torch

    torch.set_num_threads(args.threads)
    result = {"command": "python -m studies.stereopose.latency " + " ".join(argv if argv is not None else sys.argv[1:]),
              "scenes": args.scenes, "kind": args.kind, "torch_threads": args.threads, "cpus": os.cpu_count(),
              "load_average_before": os.getloadavg()}
    result["estimators"] = measure(args.estimators, args.scenes, args.kind)
    result["load_average_after"] = os.getloadavg()
    for spec, r in result["estimators"].items():
        print(f"{spec:22s} {r['objects']} objects: latency median {r['latency_ms_median']:.1f} ms (max "
              f"{r['latency_ms_max']:.1f}), network {r['network_ms_median']:.1f}, solver {r['solver_ms_median']:.1f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.json}")
    return result


if __name__ == "__main__":
    main()
