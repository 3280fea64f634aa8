"""Speed of the renderer per stage, and the llvm / scalar ratio.

    python -m envs.bench_render [--scenes 5] [--width 640 --height 480] [--spp 32] [--out FILE.json]

Renders `--scenes` random physics-settled scenes (after one warm-up scene that compiles the
kernels) and prints the mean seconds of: RGB per view, IR pair + matching, ground-truth maps of
both views, and the whole scene, with the backend used. Then renders one scene's left view with
the scalar backend at `--ratio-size` to give the scalar / llvm time ratio of the RGB stage.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from envs.camera import Intrinsics
from envs.mitsuba_scene import RenderConfig
from envs.physics import PhysicsWorld
from envs.renderer import StereoRenderer
from envs.scene_sampler import SceneSampling, compose_scene, sample_assets


def random_specs(n: int, seed: int, width: int, height: int) -> list:
    """`n` physics-settled random test-split scenes."""
    world = PhysicsWorld()
    sampling = SceneSampling(split="test", num_objects=(2, 4))
    intrinsics = Intrinsics(width, height, 600.0 * width / 640)
    specs = []
    for i in range(n):
        rng = np.random.default_rng(seed + i)
        assets = sample_assets(rng, sampling)
        world.reset(assets, rng)
        specs.append(compose_scene(rng, assets, [world.object_pose(k) for k in range(len(assets))], intrinsics, sampling))
    world.close()
    return specs


def rgb_seconds(renderer: StereoRenderer, spec, spp: int) -> float:
    """Seconds to render the left RGB view of `spec` (scene already loaded)."""
    start = time.perf_counter()
    renderer.scene.render(spec.rig.T_world_left, spp, 0)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--spp", type=int, default=RenderConfig.spp)
    parser.add_argument("--ir-spp", type=int, default=RenderConfig.ir_spp)
    parser.add_argument("--ratio-size", type=int, nargs=2, default=(160, 120))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=Path("out/bench_render.json"))
    args = parser.parse_args(argv)

    import drjit as dr

    specs = random_specs(args.scenes + 1, args.seed, args.width, args.height)
    renderer = StereoRenderer(RenderConfig(width=args.width, height=args.height, spp=args.spp, ir_spp=args.ir_spp))
    renderer.render(specs[0])  # warm-up: kernel compilation
    rows = []
    for spec in specs[1:]:
        start = time.perf_counter()
        out = renderer.render(spec)
        t = out.timings
        rows.append({"rgb_per_view": 0.5 * (t["rgb_left"] + t["rgb_right"]),
                     "ir_pair_and_matching": t["ir_render"] + t["ir_matching"], "ir_matching": t["ir_matching"],
                     "gt_maps_both_views": t["gt_maps"], "scene_load": t["load"],
                     "total": time.perf_counter() - start})
    mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}

    w, h = args.ratio_size
    small = random_specs(1, args.seed, w, h)[0]
    ratio = {}
    for backend in (renderer.backend, "scalar"):
        r = StereoRenderer(RenderConfig(width=w, height=h, spp=args.spp), backend=backend)
        r.scene.load(small)
        r.scene.set_lighting("rgb")
        rgb_seconds(r, small, args.spp)
        ratio[backend] = min(rgb_seconds(r, small, args.spp) for _ in range(2))
    result = {"backend": renderer.backend, "image": [args.width, args.height], "spp": args.spp, "ir_spp": args.ir_spp,
              "threads": dr.thread_count(), "scenes": args.scenes, "mean_seconds": mean, "per_scene": rows,
              "rgb_time_ratio": {"size": [w, h], "seconds": ratio,
                                 "scalar_over_fast": ratio["scalar"] / ratio[renderer.backend]}}
    print(f"backend {renderer.backend}, {args.width}x{args.height}, {args.spp} spp RGB, {args.ir_spp} spp IR, "
          f"{dr.thread_count()} threads, mean of {args.scenes} scenes:")
    for k, v in mean.items():
        print(f"  {k:22} {v:6.2f} s")
    print(f"  scalar / {renderer.backend} RGB time at {w}x{h}: {result['rgb_time_ratio']['scalar_over_fast']:.1f}x")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
