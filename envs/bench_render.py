"""Speed of the renderer per stage, and the llvm / scalar ratio; with `--quality`, view quality.

    python -m envs.bench_render [--scenes 5] [--width 640 --height 480] [--spp 16] [--out FILE.json]
    python -m envs.bench_render --quality [--scenes 3] [--out results/bench_quality.json]

Renders `--scenes` random physics-settled scenes (after one warm-up scene that compiles the
kernels and loads the denoiser) at the default RenderConfig (or the flags given) and prints the
mean seconds of: RGB per view (path tracing + guides, then OIDN), IR pair + matching,
ground-truth maps of both views, and the whole observation, with the backend and the load
average the run saw. Then renders one scene's left view with the scalar backend at
`--ratio-size` to give the scalar / llvm time ratio of the RGB stage. `--quality` runs
`envs.bench_quality` instead (PSNR against a reference per sampler, spp and denoising).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from envs import bench_quality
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
    parser.add_argument("--sampler", default=RenderConfig.sampler)
    parser.add_argument("--no-denoise", action="store_true", help="raw RGB views (no OIDN)")
    parser.add_argument("--quality", action="store_true", help="PSNR against a reference instead of stage timings")
    parser.add_argument("--quality-size", type=int, nargs=2, default=(320, 240))
    parser.add_argument("--reference-spp", type=int, default=1024)
    parser.add_argument("--spp-list", type=int, nargs="+", default=[4, 8, 16, 32, 64])
    parser.add_argument("--reference-cache", type=Path, default=Path("out/quality_reference"),
                        help="folder keeping the reference renders between runs")
    parser.add_argument("--ratio-size", type=int, nargs=2, default=(160, 120))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=Path("out/bench_render.json"))
    args = parser.parse_args(argv)
    if args.quality:
        return quality_main(args)

    import drjit as dr

    load_before = os.getloadavg()
    specs = random_specs(args.scenes + 1, args.seed, args.width, args.height)
    config = RenderConfig(width=args.width, height=args.height, spp=args.spp, ir_spp=args.ir_spp,
                          sampler=args.sampler, denoise=not args.no_denoise)
    renderer = StereoRenderer(config)
    renderer.render(specs[0])  # warm-up: kernel compilation, denoiser network
    rows = []
    for spec in specs[1:]:
        start = time.perf_counter()
        out = renderer.render(spec)
        t = out.timings
        denoise = 0.5 * t.get("denoise", 0.0)
        rows.append({"rgb_per_view": 0.5 * (t["rgb_left"] + t["rgb_right"]) + denoise,
                     "rgb_path_and_guides_per_view": 0.5 * (t["rgb_left"] + t["rgb_right"]),
                     "denoise_per_view": denoise,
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
              "sampler": args.sampler, "denoise": config.denoise, "threads": dr.thread_count(),
              "load_average_1_5_15min": {"before": list(load_before), "after": list(os.getloadavg())},
              "scenes": args.scenes, "mean_seconds": mean, "per_scene": rows,
              "rgb_time_ratio": {"size": [w, h], "seconds": ratio,
                                 "scalar_over_fast": ratio["scalar"] / ratio[renderer.backend]}}
    print(f"backend {renderer.backend}, {args.width}x{args.height}, {args.spp} spp RGB ({args.sampler}, "
          f"denoise {config.denoise}), {args.ir_spp} spp IR, {dr.thread_count()} threads, "
          f"mean of {args.scenes} scenes, "
          f"load average {load_before[0]:.2f} before, {os.getloadavg()[0]:.2f} after:")
    for k, v in mean.items():
        print(f"  {k:22} {v:6.2f} s")
    print(f"  scalar / {renderer.backend} RGB time at {w}x{h}: {result['rgb_time_ratio']['scalar_over_fast']:.1f}x")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))


def quality_main(args: argparse.Namespace) -> None:
    """`--quality`: the PSNR sweep at `--quality-size`, then full-size seconds per view."""
    import drjit as dr

    load_before = os.getloadavg()
    w, h = args.quality_size
    specs = random_specs(args.scenes, args.seed, w, h)
    sweep = bench_quality.quality_sweep(specs, (w, h), args.spp_list, args.reference_spp, args.reference_cache)
    bench_quality.print_summary(sweep["summary"])
    full = random_specs(1, args.seed, args.width, args.height)[0]
    size = dict(width=args.width, height=args.height)
    today = RenderConfig(**size, spp=16, denoise=False, sample_dark_lights=True)
    candidates = [("today: independent 16 spp raw", today)]
    for sampler in bench_quality.SAMPLERS:
        candidates.append((f"{sampler} 4 spp + OIDN", RenderConfig(**size, spp=4, sampler=sampler)))
    candidates.append(("independent 8 spp + OIDN", RenderConfig(**size, spp=8)))
    for kind in bench_quality.DENOISE_GUIDES[1:]:
        candidates.append((f"independent 4 spp + OIDN {kind} guides", RenderConfig(**size, spp=4, denoise_guides=kind)))
    timing = bench_quality.full_size_timing(full, candidates)
    base = timing[candidates[0][0]]["min"]
    print(f"full-size {args.width}x{args.height} seconds per view (min of 2, interleaved), ratio to today:")
    for label, t in timing.items():
        t["ratio_to_today_min"] = t["min"] / base
        print(f"  {label:34} {t['min']:6.3f} s  {t['ratio_to_today_min']:.2f}")
    out = args.out if args.out != Path("out/bench_render.json") else Path("out/bench_quality.json")
    result = {"backend": sweep.pop("backend"), "threads": dr.thread_count(),
              "quality_size": [w, h], "reference_spp": args.reference_spp, "scenes": args.scenes, "seed": args.seed,
              "load_average_1_5_15min": {"before": list(load_before), "after": list(os.getloadavg())},
              "full_size": [args.width, args.height], "full_size_seconds_per_view": timing, **sweep}
    bench_quality.write(result, out)
    print(f"wrote {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
