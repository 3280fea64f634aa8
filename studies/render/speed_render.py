"""Speed of the renderer per stage, and the llvm / scalar ratio; with `--quality`, view quality.

    python -m studies.render.speed_render [--scenes 5] [--width 640 --height 480] [--spp 4] [--out FILE.json]
    python -m studies.render.speed_render --quality [--scenes 3] [--out results/render_quality.json]

Renders `--scenes` random physics-settled scenes (after one warm-up scene that compiles the
kernels and loads the denoiser) at the default RenderConfig (or the flags given) and prints the
mean seconds of: RGB per view (path tracing + guides, then OIDN), IR pair + matching,
ground-truth maps of both views, and the whole observation, with the backend and the load
average the run saw. Then renders one scene's left view with the scalar backend at
`--ratio-size` to give the scalar / llvm time ratio of the RGB stage. `--quality` runs
`studies.render.render_quality` instead (PSNR against a reference per sampler, spp and denoising).
A whole `env.reset` per stage (physics included), before and after a change, arms interleaved:
`studies.render.speed_observation`.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text

from envs.camera import Intrinsics
from envs.mitsuba_scene import RenderConfig
from physics.world import PhysicsWorld
from envs.renderer import StereoRenderer
from envs.scene_sampler import SceneSampling, compose_scene, sample_assets
from studies.render import render_quality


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




def observation_row(renderer: StereoRenderer, spec) -> dict:
    """Seconds per stage of one full observation (stereo RGB, IR pair + matching, GT maps)."""
    start = time.perf_counter()
    t = renderer.render(spec).timings
    denoise = 0.5 * t.get("denoise", 0.0)
    return {"rgb_per_view": 0.5 * (t["rgb_left"] + t["rgb_right"]) + denoise,
            "rgb_path_and_guides_per_view": 0.5 * (t["rgb_left"] + t["rgb_right"]), "denoise_per_view": denoise,
            "ir_pair_and_matching": t["ir_render"] + t["ir_matching"], "ir_matching": t["ir_matching"],
            "gt_maps_both_views": t["gt_maps"], "scene_load": t["load"], "total": time.perf_counter() - start}


def mean_rows(rows: list[dict]) -> dict:
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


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
    parser.add_argument("--full-size-spp", type=int, nargs="+", default=[4, 8],
                        help="spp of the independent + OIDN candidates timed at full size against today's 16 spp")
    parser.add_argument("--timing-only", action="store_true",
                        help="with --quality: only the full-size time of today's 16 spp and --full-size-spp")
    parser.add_argument("--timing-repeats", type=int, default=2, help="interleaved rounds of the full-size timing")
    parser.add_argument("--reference-cache", type=Path, default=Path("out/quality_reference"),
                        help="folder keeping the reference renders between runs")
    parser.add_argument("--ratio-size", type=int, nargs=2, default=(160, 120))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=Path("out/speed_render.json"))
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
    rows = [observation_row(renderer, spec) for spec in specs[1:]]
    mean = mean_rows(rows)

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
        print(f"  {k:30} {v:6.2f} s")
    print(f"  scalar / {renderer.backend} RGB time at {w}x{h}: {result['rgb_time_ratio']['scalar_over_fast']:.1f}x")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=1))


def quality_main(args: argparse.Namespace) -> None:
    """`--quality`: the PSNR sweep at `--quality-size`, then full-size seconds per view."""
    import drjit as dr

    load_before = os.getloadavg()
    w, h = args.quality_size
    sweep = {"backend": None, "rows": [], "summary": []}
    if not args.timing_only:
        specs = random_specs(args.scenes, args.seed, w, h)
        sweep = render_quality.quality_sweep(specs, (w, h), args.spp_list, args.reference_spp, args.reference_cache)
        render_quality.print_summary(sweep["summary"])
    full = random_specs(1, args.seed, args.width, args.height)[0]
    size = dict(width=args.width, height=args.height)
    today = RenderConfig(**size, spp=16, denoise=False, sample_dark_lights=True)
    candidates = [("today: independent 16 spp raw", today)]
    for spp in args.full_size_spp:
        candidates.append((f"independent {spp} spp + OIDN", RenderConfig(**size, spp=spp)))
    if not args.timing_only:
        for sampler in render_quality.SAMPLERS[1:]:
            candidates.append((f"{sampler} 4 spp + OIDN", RenderConfig(**size, spp=4, sampler=sampler)))
        for kind in render_quality.DENOISE_GUIDES[1:]:
            candidates.append((f"independent 4 spp + OIDN {kind} guides",
                               RenderConfig(**size, spp=4, denoise_guides=kind)))
    timing = render_quality.full_size_timing(full, candidates, args.timing_repeats)
    base = timing[candidates[0][0]]
    print(f"full-size {args.width}x{args.height} seconds per view ({args.timing_repeats} interleaved rounds), "
          "ratio to today (min / mean):")
    for label, t in timing.items():
        t["ratio_to_today_min"], t["ratio_to_today_mean"] = t["min"] / base["min"], t["mean"] / base["mean"]
        print(f"  {label:46} {t['min']:6.3f} s  {t['ratio_to_today_min']:.2f} / {t['ratio_to_today_mean']:.2f}")
    out = args.out if args.out != Path("out/speed_render.json") else Path("out/render_quality.json")
    result = {"backend": sweep.pop("backend") or StereoRenderer(RenderConfig(width=16, height=16)).backend,
              "threads": dr.thread_count(), "timing_repeats": args.timing_repeats,
              "quality_size": [w, h], "reference_spp": args.reference_spp, "scenes": args.scenes, "seed": args.seed,
              "load_average_1_5_15min": {"before": list(load_before), "after": list(os.getloadavg())},
              "full_size": [args.width, args.height], "full_size_seconds_per_view": timing, **sweep}
    render_quality.write(result, out)
    print(f"wrote {out}" + ("" if args.timing_only else f" and {out.with_suffix('.png')}"))


if __name__ == "__main__":
    main()
