"""Is there an NVIDIA GPU at all? A check that takes milliseconds and needs no package.

The full run asks this before anything is installed, so a machine without a GPU is told so at
once; whether torch and Mitsuba can use the GPU is asked after set-up (install.torch_info and
the render stage's backend probe).
"""
from __future__ import annotations

import glob
import shutil
import subprocess


def nvidia_device_nodes(pattern: str = "/dev/nvidia[0-9]*") -> list[str]:
    """Device files of NVIDIA GPUs (/dev/nvidia0, ...)."""
    return sorted(glob.glob(pattern))


def nvidia_smi_gpus(timeout: float = 20.0) -> list[str] | None:
    """Lines of `nvidia-smi -L` (one per GPU), or None when nvidia-smi is absent or fails."""
    exe = shutil.which("nvidia-smi")
    if exe is None:
        return None
    try:
        run = subprocess.run([exe, "-L"], capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if run.returncode != 0:
        return None
    return [line.strip() for line in run.stdout.splitlines() if line.strip().startswith("GPU")]


def cuda_device_problem(nodes: list[str] | None = None, smi: list[str] | None | bool = False) -> str | None:
    """None when a GPU is visible, else why not (the text of the "no CUDA device" error).

    `nodes` / `smi` replace the probes (tests); `smi=False` means "ask nvidia-smi".
    """
    nodes = nvidia_device_nodes() if nodes is None else nodes
    gpus = nvidia_smi_gpus() if smi is False else smi
    if gpus:
        return None
    if nodes and gpus is None:
        return None  # device files but no nvidia-smi (some containers): let torch decide after set-up
    if gpus == []:
        return "nvidia-smi lists no GPU"
    return "no /dev/nvidia* device and no nvidia-smi on PATH"
