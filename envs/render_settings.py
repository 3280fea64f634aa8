"""The render settings a trained network depends on, and the record of them beside a checkpoint.

    settings = render_settings(RenderConfig(spp=8))      # {"spp": 8, "ir_spp": ..., "denoise": True, ...}
    write_render_settings("assets/checkpoints/x", settings)
    read_render_settings("assets/checkpoints/x")         # the same dict, or None without a record
    differences(trained, settings)                       # {key: (trained, current)} where they differ

A network trained on one rendering (say raw 16-spp views) and evaluated on another (denoised
8-spp views) sees other images, so the benchmark warns when they differ. The record is
`render_settings.json` in the checkpoint directory: {"render_settings": {...}, "note": "..."}.
"""
from __future__ import annotations

import json
from pathlib import Path

from envs.mitsuba_scene import RenderConfig

RENDER_SETTINGS_FILE = "render_settings.json"
KEYS = ("image_size", "spp", "ir_spp", "ir_scale", "denoise", "denoise_guides", "denoise_quality", "sampler",
        "max_depth", "sample_dark_lights")
"""What changes the pixels a network sees: image size (crop scale), RGB and IR samples per pixel,
the IR images' downscale, denoising, its guides and quality, sampler, path depth, and whether
dark lights took emitter samples."""
IMPLIED = {"ir_scale": 1, "denoise_quality": "high"}
"""The value of a key for a record written before the key existed (every such rendering had it)."""

RAW_16SPP_RENDER = {"image_size": [640, 480], "spp": 16, "ir_spp": 8, "denoise": False, "denoise_guides": "none",
                   "sampler": "independent", "max_depth": 16, "sample_dark_lights": True}
"""The rendering the DFNet checkpoint's data had (16 spp raw, 8-spp IR, dark lights sampled); spp
and image size are in each train.json's data generator."""


def render_settings(config: RenderConfig) -> dict:
    """The KEYS of `config` as a JSON-ready dict."""
    return {"image_size": [config.width, config.height], "spp": config.spp, "ir_spp": config.ir_spp,
            "ir_scale": config.ir_scale, "denoise": bool(config.denoise),
            "denoise_guides": config.denoise_guides if config.denoise else "none",
            "denoise_quality": config.denoise_quality if config.denoise else "none",
            "sampler": config.sampler, "max_depth": config.max_depth,
            "sample_dark_lights": bool(config.sample_dark_lights)}


def generator_render_settings(generator: dict) -> dict:
    """The settings a data generator record (a shard manifest's "generator": width, height, spp and,
    in newer records, denoise) rendered with; RenderConfig defaults for what a generator does not set.
    A record without "denoise" predates denoised training data: it rendered raw views."""
    config = RenderConfig(width=int(generator["width"]), height=int(generator["height"]), spp=int(generator["spp"]),
                          denoise=bool(generator.get("denoise", False)))
    return render_settings(config)


def write_render_settings(checkpoint_dir: str | Path, settings: dict, note: str = "") -> Path:
    """Write `render_settings.json` into `checkpoint_dir`; returns its path."""
    unknown = sorted(set(settings) - set(KEYS))
    if unknown:
        raise ValueError(f"unknown render settings {unknown}; allowed: {KEYS}")
    path = Path(checkpoint_dir) / RENDER_SETTINGS_FILE
    path.write_text(json.dumps({"render_settings": settings, "note": note}, indent=1) + "\n")
    return path


def read_render_settings(checkpoint_dir: str | Path) -> dict | None:
    """The recorded settings of `checkpoint_dir`, or None when it has no record."""
    path = Path(checkpoint_dir) / RENDER_SETTINGS_FILE
    if not path.is_file():
        return None
    try:
        settings = json.loads(path.read_text())["render_settings"]
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{path} is not a render-settings record ({err})") from err
    if not isinstance(settings, dict):
        raise ValueError(f"{path}: render_settings must be a JSON object")
    return settings


def differences(trained: dict, current: dict) -> dict[str, tuple]:
    """{key: (trained, current)} for the keys both name whose values differ (lists and tuples
    alike); a key of IMPLIED that a record lacks counts as its implied value (a record without
    "denoise" has none of its own: "denoise_quality" is implied only beside a true "denoise")."""
    norm = lambda v: list(v) if isinstance(v, (list, tuple)) else v  # noqa: E731

    def filled(record: dict) -> dict:
        implied = {k: v for k, v in IMPLIED.items() if k != "denoise_quality" or record.get("denoise") is True}
        return {**implied, **record}

    trained, current = filled(trained), filled(current)
    return {k: (trained[k], current[k]) for k in KEYS
            if k in trained and k in current and norm(trained[k]) != norm(current[k])}


def describe(settings: dict) -> str:
    """`key=value` pairs in KEYS order, e.g. "spp=16, denoise=False"."""
    return ", ".join(f"{k}={settings[k]}" for k in KEYS if k in settings)


def checkpoint_render_settings(*checkpoint_dirs: str | Path) -> dict[str, dict | None]:
    """{directory: its recorded settings or None} for an estimator's checkpoints (its
    `trained_render_settings` attribute, which the benchmark compares with the run's)."""
    return {str(Path(d)): read_render_settings(d) for d in checkpoint_dirs}
