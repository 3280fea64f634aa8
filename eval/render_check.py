"""Does each estimator's checkpoint match the rendering the benchmark runs? (docs/benchmark.md §guarantees)

    warnings = render_setting_warnings(estimators, run_render_settings(config))

An estimator says what its networks were trained on through `trained_render_settings`
({checkpoint directory: settings dict or None}, see `envs.render_settings`); one with a
`checkpoint` directory attribute and no such attribute is read from that directory. An estimator
without checkpoints (the oracle) has nothing to compare. One warning line per estimator.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from envs.mitsuba_scene import RenderConfig
from envs.render_settings import checkpoint_render_settings, describe, differences, render_settings


def run_render_settings(config) -> dict:
    """The render settings a benchmark config renders with (RenderConfig defaults for the rest)."""
    width, height = config.image_size
    return render_settings(RenderConfig(width=int(width), height=int(height), spp=int(config.spp),
                                        denoise=bool(config.denoise),
                                        denoise_quality=config.denoise_quality))


def trained_render_settings(estimator: Any) -> dict[str, dict | None]:
    """{checkpoint directory: recorded settings or None (no record)} of `estimator`; {} if none."""
    recorded = getattr(estimator, "trained_render_settings", None)
    if recorded is not None:
        return dict(recorded)
    checkpoint = getattr(estimator, "checkpoint", None)
    if isinstance(checkpoint, (str, Path)) and Path(checkpoint).is_dir():
        return checkpoint_render_settings(checkpoint)
    return {}


def render_setting_warnings(estimators: Mapping[str, Any], current: dict) -> list[str]:
    """One line per estimator whose checkpoints were trained on other settings than `current`,
    or record none, naming the checkpoint and both settings (only the keys that differ)."""
    lines = []
    for spec, estimator in estimators.items():
        problems = []
        for checkpoint, trained in trained_render_settings(estimator).items():
            if trained is None:
                problems.append(f"checkpoint {checkpoint} records no render settings")
                continue
            diff = differences(trained, current)
            if diff:
                problems.append(f"checkpoint {checkpoint} was trained on {describe({k: v[0] for k, v in diff.items()})}"
                                f" but this run renders {describe({k: v[1] for k, v in diff.items()})}")
        if problems:
            lines.append(f"warning: estimator {spec!r}: {'; '.join(problems)} (its figures are for images it was "
                         "not trained on; retrain it, or run with its settings)")
    return lines
