"""The machine a benchmark run ran on, stored in its config.json (docs/benchmark.md §Reproducibility).

Records are bit-identical on one machine at one thread count; across CPUs Mitsuba's JIT kernels,
OIDN's kernels and PyBullet's floating point move a few outcomes. So config.json states the CPU
model, the library versions and the render backend, and a run resumed on another machine (or
with other libraries) goes on, with a warning naming what changed, and lists the environments
that made its records:

    "environment": {"cpu": ..., "cpus": ..., "machine": ..., "system": ..., "python": ...,
                    "libraries": {NAME: VERSION}, "render_backend": VARIANT},
    "resumed_environments": [{"environment": {...}, "scenes_done_before": N}, ...]   (only after such a resume)
"""
from __future__ import annotations

import os
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

LIBRARIES = ("numpy", "torch", "mitsuba", "drjit", "pybullet", "pyoidn", "opencv-python-headless")
"""Distributions whose versions can move records (rendering, denoising, physics, networks)."""
ENVIRONMENT_KEYS = ("environment", "resumed_environments")
"""config.json keys written here, not part of `BenchmarkConfig`."""


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what `platform` knows."""
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "Hardware") and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def library_versions(names: tuple[str, ...] = LIBRARIES) -> dict[str, str]:
    """{distribution: version} of the installed `names` ('not installed' where absent)."""
    out = {}
    for name in names:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def render_backend() -> str:
    """The Mitsuba variant this machine renders with (`envs.backend.select_backend`, cached per machine)."""
    from envs.backend import select_backend

    return select_backend().variant


def run_environment() -> dict:
    """This machine's environment entry (see the module docstring)."""
    return {"cpu": cpu_model(), "cpus": os.cpu_count(), "machine": platform.machine(), "system": platform.system(),
            "python": platform.python_version(), "libraries": library_versions(), "render_backend": render_backend()}


def differences(stored: dict, current: dict) -> list[str]:
    """Dotted names of the entries that differ between two environments ("cpu", "libraries.numpy", ...)."""
    out = []
    for key in sorted(set(stored) | set(current)):
        a, b = stored.get(key), current.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{key}.{sub}" for sub in differences(a, b)]
        elif a != b:
            out.append(key)
    return out


def environment_fields(stored_config: dict | None, current: dict, scenes_done: int) -> tuple[dict, list[str]]:
    """(the config.json environment keys of a run going on now on `current`, what differs from the
    stored run's last environment). `stored_config`: the stored config.json (None for a new run);
    `scenes_done`: its finished scenes. A stored run without an environment (written before these
    keys) takes the current one."""
    if not stored_config or "environment" not in stored_config:
        return {"environment": current}, []
    fields = {k: stored_config[k] for k in ENVIRONMENT_KEYS if k in stored_config}
    resumed = list(fields.get("resumed_environments", []))
    last = resumed[-1]["environment"] if resumed else fields["environment"]
    changed = differences(last, current)
    if changed:
        fields["resumed_environments"] = resumed + [{"environment": current, "scenes_done_before": scenes_done}]
    return fields, changed
