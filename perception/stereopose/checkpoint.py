"""StereoPose checkpoints: the one checkpoint module (`perception.training.checkpoint`) bound to
StereoPoseConfig and StereoPoseNet.

    save_checkpoint("assets/checkpoints/stereopose_cpu", model, {"steps": 3000, ...})
    model = load_model("assets/checkpoints/stereopose_cpu", device="cpu")
"""
from __future__ import annotations

from pathlib import Path

import torch

from perception.stereopose.config import StereoPoseConfig
from perception.stereopose.model import StereoPoseNet
from perception.training import checkpoint as ckpt
from perception.training.checkpoint import (CONFIG_FILE, MODEL_FILE, TRAIN_FILE, CheckpointError,  # noqa: F401
                                            load_resume_state, load_state_dict, save_resume_state)


def save_checkpoint(directory: str | Path, model: StereoPoseNet, train_info: dict | None = None) -> Path:
    """Write model.pt (CPU state_dict), config.json (`model.config`) and train.json (if given)."""
    return ckpt.save_checkpoint(directory, model, model.config, train_info)


def load_config(directory: str | Path) -> StereoPoseConfig:
    """The StereoPoseConfig stored in a checkpoint directory."""
    return ckpt.load_config(directory, StereoPoseConfig)


def load_model(directory: str | Path, device: str | torch.device = "cpu") -> StereoPoseNet:
    """The checkpoint's StereoPoseNet in eval mode on `device`.

    Raises CheckpointError when the directory or a file is missing, or when the state_dict does
    not fit the network built from config.json (names or shapes differ).
    """
    return ckpt.load_checkpoint(directory, StereoPoseConfig, StereoPoseNet, device=device)[0]
