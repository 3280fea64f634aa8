"""Checkpoints (DESIGN §10): a directory with model.pt (state_dict only), config.json, train.json.

    save_checkpoint("assets/checkpoints/stereopose_cpu", model, {"steps": 3000, ...})
    model = load_model("assets/checkpoints/stereopose_cpu", device="cpu")

`model.pt` loads with torch.load(path, weights_only=True). Training state for --resume (optimizer,
schedule, step) lives apart in `resume/state.pt`, which is not part of the shipped checkpoint.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import torch

from perception.stereopose.config import StereoPoseConfig
from perception.stereopose.model import StereoPoseNet

MODEL_FILE, CONFIG_FILE, TRAIN_FILE = "model.pt", "config.json", "train.json"
RESUME_FILE = Path("resume") / "state.pt"


class CheckpointError(RuntimeError):
    """A checkpoint directory is missing, incomplete, or does not match its config."""


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def save_checkpoint(directory: str | Path, model: StereoPoseNet, train_info: dict | None = None) -> Path:
    """Write model.pt (CPU state_dict), config.json and train.json (if given) atomically."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    _atomic_write(directory / MODEL_FILE, lambda p: torch.save(state, p))
    _atomic_write(directory / CONFIG_FILE, lambda p: p.write_text(model.config.to_json()))
    if train_info is not None:
        _atomic_write(directory / TRAIN_FILE, lambda p: p.write_text(json.dumps(train_info, indent=2)))
    return directory


def load_config(directory: str | Path) -> StereoPoseConfig:
    """The StereoPoseConfig stored in a checkpoint directory."""
    path = Path(directory) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(f"no {CONFIG_FILE} in checkpoint directory {directory}")
    try:
        return StereoPoseConfig.from_json(path.read_text())
    except (ValueError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: not a valid StereoPose config ({err})") from err


def load_state_dict(directory: str | Path) -> dict[str, torch.Tensor]:
    """model.pt of a checkpoint directory, loaded with weights_only=True on the CPU."""
    directory = Path(directory)
    if not directory.is_dir():
        raise CheckpointError(f"checkpoint directory {directory} does not exist")
    path = directory / MODEL_FILE
    if not path.is_file():
        raise CheckpointError(f"no {MODEL_FILE} in checkpoint directory {directory}")
    return torch.load(path, map_location="cpu", weights_only=True)


def load_model(directory: str | Path, device: str | torch.device = "cpu") -> StereoPoseNet:
    """The checkpoint's StereoPoseNet in eval mode on `device`.

    Raises CheckpointError when the directory or a file is missing, or when the state_dict does
    not fit the network built from config.json (names or shapes differ).
    """
    state = load_state_dict(directory)
    config = load_config(directory)
    model = StereoPoseNet(config)
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    wrong = sorted(k for k in set(expected) & set(state) if expected[k].shape != state[k].shape)
    if missing or unexpected or wrong:
        details = "; ".join(f"{label}: {names[:5]}{' ...' if len(names) > 5 else ''}"
                            for label, names in (("missing", missing), ("unexpected", unexpected),
                                                 ("shape mismatch", wrong)) if names)
        raise CheckpointError(f"{directory}: {MODEL_FILE} does not match {CONFIG_FILE} ({details})")
    model.load_state_dict(state)
    return model.to(device).eval()


def save_resume_state(directory: str | Path, state: dict) -> Path:
    """Write the training state (optimizer, scheduler, step, ...) for --resume."""
    path = Path(directory) / RESUME_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(path, lambda p: torch.save(state, p))
    return path


def load_resume_state(directory: str | Path) -> dict:
    """The training state written by `save_resume_state`; CheckpointError when absent."""
    path = Path(directory) / RESUME_FILE
    if not path.is_file():
        raise CheckpointError(f"cannot resume: no training state at {path}")
    return torch.load(path, map_location="cpu", weights_only=True)
