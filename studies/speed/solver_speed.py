"""Speed of StereoPose per object: network (crops + batched forward) vs pose solve.

    python -m studies.speed.solver_speed [--checkpoint DIR] [--config cpu] [--scenes 3]
        [--repeats 5] [--threads 2] [--json OUT.json]

Network: the estimator on env observations (640x480, all categories) — with no --checkpoint a
randomly initialised network of --config, which costs the same as a trained one. Solver: the
random network's NOCS make the solver give up early, so the solve is timed on the estimator's
own crops and samples filled with the env's ground-truth NOCS maps (nearest pixel) instead,
in both modes; the pose errors of those solves are printed as a sanity check. Medians over
--repeats runs; per-object network time = batch time / objects in the batch.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from assets.categories import SYMMETRIC
from perception.api import Observation
from perception.stereopose.estimator import StereoPoseEstimator, correspondences, prepare_object
from perception.stereopose.solver import solve
from perception.stereopose.solver_types import PoseSolution, SolverConfig


def map_nocs(maps: dict, slot: int, crop, crop_size: int) -> dict[str, np.ndarray]:
    """Ground-truth NOCS (1, M, 3) at the crop's sampled pixels (nearest full-image pixel; NaN off the object)."""
    out = {}
    for v, view in enumerate(("left", "right")):
        uv = np.rint(crop.boxes[v].to_full(crop.pixels[v], crop_size)).astype(int)
        h, w = maps[f"{view}_instance"].shape
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        u, vv = np.clip(uv[:, 0], 0, w - 1), np.clip(uv[:, 1], 0, h - 1)
        on = inside & (maps[f"{view}_instance"][vv, u] == slot)
        for surface in ("front", "back"):
            q = maps[f"{view}_{surface}"][vv, u].astype(np.float64)
            q[~on] = np.nan
            out[f"{view}_{surface}"] = q[None]
    return out


def pose_errors(result: PoseSolution, truth: dict) -> tuple[float, float]:
    """(rotation error deg with the y-axis rule for bottle/cup, translation error mm)."""
    R = np.asarray(truth["R"])
    if SYMMETRIC[truth["category"]]:
        rot = np.degrees(np.arccos(np.clip(R[:, 1] @ result.R[:, 1], -1, 1)))
    else:
        rot = np.degrees(np.arccos(np.clip((np.trace(R @ result.R.T) - 1) / 2, -1, 1)))
    return float(rot), float(1000 * np.linalg.norm(result.t - np.asarray(truth["t"])))


def run(checkpoint: str | None, config_name: str, scenes: int, repeats: int, seed: int = 0) -> dict:
    import gymnasium as gym

    from perception.stereopose import StereoPoseNet, get_config, save_checkpoint

    random_weights = checkpoint is None
    with tempfile.TemporaryDirectory() as tmp:
        if random_weights:
            torch.manual_seed(seed)
            checkpoint = str(save_checkpoint(Path(tmp) / "random", StereoPoseNet(get_config(config_name))))
        estimator = StereoPoseEstimator(checkpoint, device="cpu")
    crop_size = estimator.model.config.model.crop_size
    env = gym.make("envs:TransparentGrasp-v0", image_size=[640, 480], spp=4, depth_sensor="none",
                   ground_truth_maps=True, num_objects=[3, 4])
    network, solver = [], {"decoupled": [], "umeyama": []}
    errors = {"decoupled": [], "umeyama": []}
    failures = {"decoupled": 0, "umeyama": 0}
    for scene in range(scenes):
        obs_dict, info = env.reset(seed=seed + scene)
        obs = Observation.from_dict(obs_dict)
        estimator.estimate(obs)  # warm-up
        runs = []
        for _ in range(repeats):
            estimator.estimate(obs)
            runs.append(estimator.last_report["network_s_per_object"])
        network.append(float(np.median(runs)))
        truth = {o["slot"]: o for o in info["objects"]}
        for slot, category in obs.slots():
            crop = prepare_object(obs, slot, category, estimator.model.config, 1.25, estimator.n_points, 0)
            if isinstance(crop, str):
                continue
            nocs = map_nocs(info["maps"], slot, crop, crop_size)
            nocs["reconstruction"] = np.concatenate([nocs["left_front"][0], nocs["left_back"][0]])[None]
            data = correspondences(crop, nocs, 0, obs, crop_size, use_back=True)
            for mode in solver:
                times = []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    result = solve(data, SolverConfig(mode=mode))
                    times.append(time.perf_counter() - t0)
                solver[mode].append(float(np.median(times)))
                if isinstance(result, PoseSolution):
                    errors[mode].append(pose_errors(result, truth[slot]))
                else:
                    failures[mode] += 1
    env.close()
    out = {"checkpoint": f"random {config_name}" if random_weights else checkpoint,
           "config": estimator.model.config.name, "crop_size": crop_size, "points_per_view": estimator.n_points,
           "torch_threads": torch.get_num_threads(), "cpus": os.cpu_count(), "load_average": os.getloadavg(),
           "scenes": scenes, "repeats": repeats, "network_ms_per_object": 1000 * float(np.median(network))}
    for mode in solver:
        err = np.array(errors[mode]) if errors[mode] else np.zeros((0, 2))
        out[f"solver_{mode}_ms_per_object"] = 1000 * float(np.median(solver[mode])) if solver[mode] else None
        out[f"total_{mode}_ms_per_object"] = out["network_ms_per_object"] + (out[f"solver_{mode}_ms_per_object"] or 0)
        out[f"gt_maps_{mode}"] = {"objects": len(solver[mode]), "failures": failures[mode],
                                  "rot_err_deg_median": float(np.median(err[:, 0])) if len(err) else None,
                                  "trans_err_mm_median": float(np.median(err[:, 1])) if len(err) else None}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="a trained checkpoint (default: random weights)")
    parser.add_argument("--config", default="cpu", help="config of the random network without --checkpoint")
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    result = run(args.checkpoint, args.config, args.scenes, args.repeats)
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
