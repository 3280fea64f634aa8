"""RGB view quality against time: PSNR to a high-spp reference per sampler, spp and denoising.

    python -m studies.render.speed_render --quality [--scenes 3] [--quality-size 320 240] [--reference-spp 1024]

For each random physics-settled scene the left view is rendered once at `--reference-spp`
(independent sampler, in chunks of 64 spp averaged, cached in `--reference-cache`) and then for
every sampler in SAMPLERS and spp in `--spp-list`, raw and denoised by OIDN on the colour alone;
for the independent sampler also with each kind of guides (DENOISE_GUIDES: first-hit albedo
and normal, through-glass albedo). PSNR is taken on the 8-bit sRGB image the env hands out,
both images exposed with the reference's gain, over the whole image and over the glass pixels
(left instance mask). Seconds per view: raw = path tracing; denoised = path tracing + guide
pass + OIDN. "today" is the earlier default rendering (independent sampler, dark lights sampled,
16 spp, raw). Then the full-size seconds per view of "today" and the denoised candidates,
interleaved in one run, give the time ratio. Writes JSON and a PNG of PSNR against seconds.
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np

from envs.gt_maps import view_truth
from envs.mitsuba_scene import DENOISE_GUIDES, SAMPLERS, RenderConfig
from envs.renderer import StereoRenderer, exposure_gain
from envs.textures import linear_to_srgb8

REFERENCE_CHUNK = 64


def psnr(image: np.ndarray, reference: np.ndarray, pixels: np.ndarray | None = None) -> float:
    """PSNR in dB of uint8 `image` against uint8 `reference` over `pixels` (H, W bool; None = all)."""
    diff = image.astype(np.float64) - reference.astype(np.float64)
    if pixels is not None:
        diff = diff[pixels]
    mse = float(np.mean(diff ** 2))
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0 ** 2 / mse)


def reference_view(renderer: StereoRenderer, T: np.ndarray, spp: int, seed: int,
                   cache: Path | None = None) -> np.ndarray:
    """Mean of `spp / REFERENCE_CHUNK` independent renders (bounded memory), linear (H, W, 3).
    With `cache` (a folder) the result is kept there per (size, spp, seed, pose) and reused."""
    c = renderer.config
    pose = hashlib.sha1(np.asarray(T, np.float64).round(9).tobytes()).hexdigest()[:10]
    key = f"{c.width}x{c.height}_{spp}spp_seed{seed}_{pose}"
    path = cache / f"reference_{key}.npy" if cache is not None else None
    if path is not None and path.is_file():
        return np.load(path)
    chunks = max(spp // REFERENCE_CHUNK, 1)
    total = np.zeros((renderer.config.height, renderer.config.width, 3), np.float64)
    for k in range(chunks):
        total += renderer.scene.render(T, min(spp, REFERENCE_CHUNK), seed + 1000 + k)
    reference = (total / chunks).astype(np.float32)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path, reference)
    return reference


def scene_reference(renderer: StereoRenderer, spec, spp: int, cache: Path | None = None
                    ) -> tuple[float, np.ndarray, np.ndarray]:
    """Load `spec` into `renderer` (lit for RGB) and return its left view's reference exposure
    gain, the reference as the env's 8-bit sRGB (H, W, 3) and the glass pixels (H, W) bool."""
    T, seed = spec.rig.T_world_left, int(spec.seed) % (2**31)
    renderer.scene.load(spec)
    renderer.scene.set_lighting("rgb")
    reference = reference_view(renderer, T, spp, seed, cache)
    gain = exposure_gain(reference)
    glass = view_truth(renderer.caster, spec.objects, spec.rig.intrinsics, T, with_back=False).instance_mask > 0
    return gain, linear_to_srgb8(reference * gain), glass


def raw_view(renderer: StereoRenderer, T: np.ndarray, spp: int, seed: int) -> tuple[np.ndarray, float]:
    start = time.perf_counter()
    image = renderer.scene.render(T, spp, seed)
    return image, time.perf_counter() - start


def denoised_view(renderer: StereoRenderer, raw: np.ndarray, raw_seconds: float, T: np.ndarray, seed: int,
                  guides: str = "none") -> tuple[np.ndarray, float]:
    """Denoise `raw` (with `guides` of that kind rendered now); seconds include the raw render's."""
    start = time.perf_counter()
    if guides != "none":
        aux = renderer.scene.render_guides(T, seed, kind=guides)
        image = renderer.denoiser(raw, aux[..., :3], aux[..., 3:])
    else:
        image = renderer.denoiser(raw)
    return image, raw_seconds + time.perf_counter() - start


def effective_spp(mi, sampler: str, spp: int) -> int:
    """The sample count Mitsuba's `sampler` really takes for a requested `spp`."""
    return int(mi.load_dict({"type": sampler, "sample_count": spp}).sample_count())


def quality_sweep(specs: list, size: tuple[int, int], spp_list: list[int], reference_spp: int,
                  cache: Path | None = None) -> dict:
    """PSNR (whole, glass) and seconds per view for every sampler x spp x denoising on `specs`."""
    w, h = size
    renderers = {s: StereoRenderer(RenderConfig(width=w, height=h, sampler=s), sensor="none") for s in SAMPLERS}
    today = StereoRenderer(RenderConfig(width=w, height=h, sample_dark_lights=True, denoise=False), sensor="none")
    mi = today.scene.mi
    rows = []
    for n, spec in enumerate(specs):
        T, seed = spec.rig.T_world_left, int(spec.seed) % (2**31)
        gain, ref8, glass = scene_reference(today, spec, reference_spp, cache)

        def record(label: str, sampler: str, spp: int, denoise: str, image: np.ndarray, seconds: float) -> None:
            img8 = linear_to_srgb8(image * gain)
            rows.append({"scene": n, "label": label, "sampler": sampler, "spp": spp,
                         "effective_spp": effective_spp(mi, sampler, spp), "denoise": denoise,
                         "seconds": seconds, "psnr_all": psnr(img8, ref8), "psnr_glass": psnr(img8, ref8, glass)})

        today.scene.render(T, 16, seed)  # warm-up: kernels are compiled per spp
        image, seconds = raw_view(today, T, 16, seed)
        record("today", "independent", 16, "off", image, seconds)
        for sampler, r in renderers.items():
            r.scene.load(spec)
            r.scene.set_lighting("rgb")
            if n == 0:  # warm-up: kernels (compiled per spp), the guide pass and the OIDN network
                for spp in spp_list:
                    r.scene.render(T, spp, seed)
                r.rgb_view(T, seed)
                for kind in DENOISE_GUIDES[1:]:
                    r.scene.render_guides(T, seed, kind=kind)
            for spp in spp_list:
                raw, seconds = raw_view(r, T, spp, seed)
                record(f"{sampler} raw", sampler, spp, "off", raw, seconds)
                record(f"{sampler} + OIDN", sampler, spp, "none", *denoised_view(r, raw, seconds, T, seed))
                if sampler == SAMPLERS[0]:
                    for kind in DENOISE_GUIDES[1:]:
                        record(f"{sampler} + OIDN {kind} guides", sampler, spp, kind,
                               *denoised_view(r, raw, seconds, T, seed, kind))
        print(f"  quality scene {n + 1}/{len(specs)} done", flush=True)
    return {"backend": today.backend, "rows": rows, "summary": summarize(rows)}


def summarize(rows: list[dict]) -> list[dict]:
    """Mean over scenes per (label, spp)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["label"], r["spp"]), []).append(r)
    out = []
    for (label, spp), rs in groups.items():
        out.append({"label": label, "sampler": rs[0]["sampler"], "spp": spp, "effective_spp": rs[0]["effective_spp"],
                    "denoise": rs[0]["denoise"], "scenes": len(rs),
                    **{k: float(np.mean([r[k] for r in rs])) for k in ("seconds", "psnr_all", "psnr_glass")}})
    return out


def full_size_timing(spec, candidates: list[tuple[str, RenderConfig]], repeats: int = 2) -> dict:
    """Seconds per RGB view (render + guides + denoise where configured) at full size, the
    candidates interleaved `repeats` times so that machine load hits them alike; min and mean."""
    renderers = {}
    for label, config in candidates:
        r = StereoRenderer(config, sensor="none")
        r.scene.load(spec)
        r.scene.set_lighting("rgb")
        r.rgb_view(spec.rig.T_world_left, 0)  # warm-up
        renderers[label] = r
    times: dict[str, list[float]] = {label: [] for label in renderers}
    for k in range(repeats):
        for label, r in renderers.items():
            start = time.perf_counter()
            r.rgb_view(spec.rig.T_world_left, k + 1)
            times[label].append(time.perf_counter() - start)
    return {label: {"min": min(t), "mean": float(np.mean(t)), "all": t} for label, t in times.items()}


def plot(summary: list[dict], path: Path) -> None:
    """Glass and whole-image PSNR against seconds per view, and glass PSNR against samples per
    pixel (free of the machine's load, which the seconds carry), one line per label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(18, 4.8))
    labels = list(dict.fromkeys(s["label"] for s in summary))
    for ax, key, title in ((axes[0], "psnr_glass", "glass pixels"), (axes[1], "psnr_all", "whole image")):
        for label in labels:
            pts = sorted((s for s in summary if s["label"] == label), key=lambda s: s["spp"])
            today = dict(marker="*", markersize=14, linestyle="none", color="k")
            style = today if label == "today" else dict(marker="o", linestyle="--" if "raw" in label else "-")
            ax.plot([p["seconds"] for p in pts], [p[key] for p in pts], label=label, **style)
            for p in pts:
                ax.annotate(str(p["spp"]), (p["seconds"], p[key]), fontsize=7, xytext=(2, 2),
                            textcoords="offset points")
        ax.set_xscale("log")
        ax.set_xlabel("seconds per view (quality size)")
        ax.set_ylabel("PSNR (dB) vs reference")
        ax.set_title(f"RGB view quality: {title}")
        ax.grid(True, alpha=0.3)
    for label in labels:
        pts = sorted((s for s in summary if s["label"] == label), key=lambda s: s["effective_spp"])
        style = dict(marker="*", markersize=14, linestyle="none", color="k") if label == "today" else \
            dict(marker="o", linestyle="--" if "raw" in label else "-")
        axes[2].plot([p["effective_spp"] for p in pts], [p["psnr_glass"] for p in pts], label=label, **style)
    axes[2].set_xscale("log", base=2)
    axes[2].set_xlabel("samples per pixel (as the sampler takes them)")
    axes[2].set_ylabel("glass PSNR (dB) vs reference")
    axes[2].set_title("glass pixels against spp")
    axes[2].grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(result: dict, out: Path) -> None:
    """`result` as JSON to `out`, and its plot beside it (when it has a sweep)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    if result["summary"]:
        plot(result["summary"], out.with_suffix(".png"))


def print_summary(summary: list[dict]) -> None:
    print(f"{'config':32} {'spp':>4} {'eff':>4} {'s/view':>7} {'all dB':>7} {'glass dB':>8}")
    for s in summary:
        print(f"{s['label']:32} {s['spp']:4d} {s['effective_spp']:4d} {s['seconds']:7.3f} "
              f"{s['psnr_all']:7.2f} {s['psnr_glass']:8.2f}")
