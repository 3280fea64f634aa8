"""How the active-stereo sensor fails on glass, against an opaque twin and the table.

    python -m studies.render.sensor_study --scenes 20 --out out/sensor_study [--ir-spp 8]

Each random (physics-settled) scene is sensed twice: with glass objects and with the same
objects as grey diffuse solids (the opaque twin, as in the TOD dataset). On the pixels the
matcher can cover (columns right of the left band the disparity search leaves blank), it reports
the fraction of pixels with no reading and, of the readings, the fraction off the ground-truth
depth by more than 1 cm — for glass pixels, opaque-twin pixels and table pixels. Writes JSON.
"""
from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from envs.camera import Intrinsics
from envs.mitsuba_scene import RenderConfig
from physics.world import PhysicsWorld
from envs.render_settings import render_settings
from envs.renderer import StereoRenderer
from envs.scene_sampler import SceneSampling, compose_scene, sample_assets
from envs.sensors.active_stereo import disparity_range


def failure_stats(depth: np.ndarray, depth_gt: np.ndarray, pixels: np.ndarray, tolerance: float = 0.01) -> dict:
    """Missing fraction and wrong fraction (of valid readings, |error| > tolerance) over `pixels`."""
    n = int(pixels.sum())
    valid = pixels & (depth > 0)
    wrong = valid & (np.abs(depth - depth_gt) > tolerance)
    return {"pixels": n, "missing": int(n - valid.sum()), "valid": int(valid.sum()), "wrong": int(wrong.sum())}


def summarize(counts: dict[str, dict]) -> dict[str, dict]:
    """Fractions from accumulated counts."""
    return {k: {"pixels": c["pixels"], "missing_fraction": c["missing"] / max(c["pixels"], 1),
                "wrong_fraction_of_valid": c["wrong"] / max(c["valid"], 1)} for k, c in counts.items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--ir-spp", type=int, default=RenderConfig.ir_spp)
    parser.add_argument("--out", type=Path, default=Path("out/sensor_study"))
    args = parser.parse_args(argv)

    config = RenderConfig(width=args.width, height=args.height, ir_spp=args.ir_spp)
    glass = StereoRenderer(config)
    opaque = StereoRenderer(replace(config, opaque=True))
    intrinsics = Intrinsics(args.width, args.height, 600.0 * args.width / 640)
    first_column = disparity_range(glass.stereo, args.width)
    keys = ("glass", "opaque_twin", "table_glass_scene", "table_opaque_scene")
    counts = {k: {"pixels": 0, "missing": 0, "valid": 0, "wrong": 0} for k in keys}
    world = PhysicsWorld()
    sampling = SceneSampling(split="test", num_objects=(2, 4))
    for i in tqdm(range(args.scenes), desc="sensor study"):
        rng = np.random.default_rng(args.seed + i)
        assets = sample_assets(rng, sampling)
        world.reset(assets, rng)
        spec = compose_scene(rng, assets, [world.object_pose(k) for k in range(len(assets))], intrinsics, sampling)
        coverable = np.zeros((args.height, args.width), bool)
        coverable[:, first_column:] = True
        for renderer, obj_key, table_key in ((glass, "glass", "table_glass_scene"),
                                             (opaque, "opaque_twin", "table_opaque_scene")):
            depth, truth = renderer.render_sensor_only(spec)
            on_object = coverable & (truth.instance_mask > 0)
            on_table = coverable & (truth.instance_mask == 0) & (truth.depth > 0)
            for key, pixels in ((obj_key, on_object), (table_key, on_table)):
                for name, value in failure_stats(depth, truth.depth, pixels).items():
                    counts[key][name] += value
    world.close()
    result = {"scenes": args.scenes, "image": [args.width, args.height], "backend": glass.backend,
              "render_settings": render_settings(config),
              "matcher_first_column": first_column, "stats": summarize(counts)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sensor_study.json").write_text(json.dumps(result, indent=1))
    print(f"{'surface':20} {'pixels':>9} {'missing':>8} {'off > 1 cm (of valid)':>22}")
    for key, s in result["stats"].items():
        print(f"{key:20} {s['pixels']:9d} {100 * s['missing_fraction']:7.1f}% {100 * s['wrong_fraction_of_valid']:21.1f}%")


if __name__ == "__main__":
    main()
