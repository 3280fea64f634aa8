"""OIDN's quality modes for the RGB views: glass PSNR against the 1024-spp reference, and seconds.

    python -m studies.render.denoise_modes [--scenes 3] [--seed 7] [--size 320 240] [--threads 1] \
        [--out results/denoise_modes.json]

The scenes, reference and PSNR are those of the quality bench (`studies.render.render_quality`:
the same random physics-settled scenes for a seed, the left view, the reference at 1024 spp in
chunks, PSNR on the env's 8-bit sRGB image over the whole view and over the glass pixels). Each
scene's 4-spp raw view is rendered once and denoised in every mode of `envs.denoise.QUALITIES`,
so the modes differ by the denoiser alone. Then the seconds of denoising one full-size (640x480)
view (a synthetic noisy image: OIDN's cost depends on the size, not the content), per mode, at
`--threads` (make bench's workers denoise on one thread each): the minimum of `--repeats`
CPU-time measurements, which other jobs on the machine inflate less than wall time.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from eval.bench.environment import cpu_model
from envs.denoise import QUALITIES, Denoiser
from envs.mitsuba_scene import RenderConfig
from envs.renderer import StereoRenderer
from envs.textures import linear_to_srgb8
from studies.render.render_quality import psnr, scene_reference


def mode_quality(specs: list, size: tuple[int, int], reference_spp: int, cache: Path | None) -> list[dict]:
    """Per scene and mode: PSNR (whole view, glass pixels) of the denoised 4-spp view."""
    w, h = size
    renderer = StereoRenderer(RenderConfig(width=w, height=h), sensor="none")
    reference_renderer = StereoRenderer(RenderConfig(width=w, height=h, sample_dark_lights=True, denoise=False),
                                        sensor="none")
    denoisers = {q: Denoiser("cpu", quality=q) for q in QUALITIES}
    rows = []
    for n, spec in enumerate(specs):
        T, seed = spec.rig.T_world_left, int(spec.seed) % (2**31)
        gain, ref8, glass = scene_reference(reference_renderer, spec, reference_spp, cache)
        renderer.scene.load(spec)
        renderer.scene.set_lighting("rgb")
        raw = renderer.scene.render(T, renderer.config.spp, seed)
        for quality, denoiser in denoisers.items():
            img8 = linear_to_srgb8(denoiser(raw) * gain)
            rows.append({"scene": n, "quality": quality, "psnr_all": psnr(img8, ref8), "psnr_glass": psnr(img8, ref8, glass)})
        print(f"  scene {n + 1}/{len(specs)}: " + ", ".join(f"{r['quality']} {r['psnr_glass']:.2f} dB"
                                                            for r in rows[-len(denoisers):]), flush=True)
    for denoiser in denoisers.values():
        denoiser.close()
    return rows


def mode_seconds(threads: int, repeats: int, size: tuple[int, int] = (640, 480)) -> dict[str, float]:
    """CPU seconds (minimum over `repeats`) to denoise one view of `size` per mode."""
    w, h = size
    image = np.random.default_rng(0).gamma(1.0, 1.0, (h, w, 3)).astype(np.float32)
    seconds = {}
    for quality in QUALITIES:
        denoiser = Denoiser("cpu", threads=threads, quality=quality)
        denoiser(image)  # the network is loaded on the first call
        times = []
        for _ in range(repeats):
            start = time.process_time()
            denoiser(image)
            times.append(time.process_time() - start)
        seconds[quality] = min(times)
        denoiser.close()
    return seconds


def summarize(rows: list[dict]) -> dict[str, dict[str, float]]:
    """Per mode: mean PSNR (whole, glass) and the mean paired glass difference to "high"."""
    high = {r["scene"]: r["psnr_glass"] for r in rows if r["quality"] == "high"}
    out = {}
    for quality in QUALITIES:
        mine = [r for r in rows if r["quality"] == quality]
        out[quality] = {"psnr_all": float(np.mean([r["psnr_all"] for r in mine])),
                        "psnr_glass": float(np.mean([r["psnr_glass"] for r in mine])),
                        "glass_minus_high": float(np.mean([r["psnr_glass"] - high[r["scene"]] for r in mine]))}
    return out


def main(argv: list[str] | None = None) -> dict:
    from studies.render.speed_render import random_specs

    parser = argparse.ArgumentParser(prog="python -m studies.render.denoise_modes", description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=7, help="the quality bench's scene seed")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240), help="the quality bench's size")
    parser.add_argument("--reference-spp", type=int, default=1024)
    parser.add_argument("--reference-cache", type=Path, default=Path("out/quality_reference"))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("out/denoise_modes.json"))
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    specs = random_specs(args.scenes, args.seed, *args.size)
    rows = mode_quality(specs, tuple(args.size), args.reference_spp, args.reference_cache)
    seconds = mode_seconds(args.threads, args.repeats)
    result = {"scenes": args.scenes, "seed": args.seed, "size": list(args.size), "reference_spp": args.reference_spp,
              "spp": RenderConfig.spp, "threads": args.threads, "cpu_seconds_per_640x480_view": seconds,
              "summary": summarize(rows), "rows": rows, "cpu": cpu_model(),
              "load_average_1_5_15min": {"before": list(load_before), "after": list(os.getloadavg())}}
    for quality, s in result["summary"].items():
        print(f"{quality:9} glass {s['psnr_glass']:.2f} dB ({s['glass_minus_high']:+.2f} vs high), all "
              f"{s['psnr_all']:.2f} dB, {seconds[quality]:.3f} CPU s per 640x480 view at {args.threads} thread(s)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
