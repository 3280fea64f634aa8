"""Where training and inference run: the device name a command takes, and torch's CPU threads."""
from __future__ import annotations

import torch


def resolve_device(name: str = "auto") -> torch.device:
    """'auto' -> CUDA when available, else CPU; otherwise torch.device(name)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def set_threads(threads: int | None) -> None:
    """torch's CPU threads (None or 0: leave torch's default)."""
    if threads:
        torch.set_num_threads(threads)
