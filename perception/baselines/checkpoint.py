"""Checkpoints of the baselines (DESIGN §10): a directory with model.pt, config.json, train.json.

    save_checkpoint(out, model, config, {"command": ..., "data": ...})
    model, config = load_checkpoint(out, DFNetConfig, DFNet, make_command="python -m ...")

`model.pt` is a CPU state_dict that loads with torch.load(path, weights_only=True). A missing
or incompatible checkpoint raises `CheckpointError` naming the path and the command that makes it.
The resume state (optimizer, step) is StereoPose's `resume/state.pt`, not part of what ships.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, TypeVar

import torch
from torch import nn

from assets.atomic import atomic_write
from perception.baselines.config_io import config_from_json, config_to_json
from perception.stereopose.checkpoint import CheckpointError, load_resume_state, load_weights, save_resume_state

MODEL_FILE, CONFIG_FILE, TRAIN_FILE = "model.pt", "config.json", "train.json"
CHECKPOINT_ROOT = Path(__file__).resolve().parents[2] / "assets" / "checkpoints"
"""Where shipped checkpoints live: assets/checkpoints/<name>/."""

C = TypeVar("C")

__all__ = ["CHECKPOINT_ROOT", "CheckpointError", "save_checkpoint", "load_checkpoint", "read_train_info",
           "save_resume_state", "load_resume_state", "state_dict_problems"]



def save_checkpoint(directory: str | Path, model: nn.Module, config, train_info: dict | None = None) -> Path:
    """Write model.pt (CPU state_dict), config.json and train.json (if given), each atomically."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    atomic_write(directory / MODEL_FILE, lambda p: torch.save(state, p))
    atomic_write(directory / CONFIG_FILE, lambda p: p.write_text(config_to_json(config)))
    if train_info is not None:
        atomic_write(directory / TRAIN_FILE, lambda p: p.write_text(json.dumps(train_info, indent=2)))
    return directory


def state_dict_problems(expected: dict[str, torch.Tensor], state: dict[str, torch.Tensor]) -> str:
    """'' when `state` fits `expected` (same names and shapes), else a short description."""
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    wrong = sorted(k for k in set(expected) & set(state) if expected[k].shape != state[k].shape)
    return "; ".join(f"{label}: {names[:4]}{' ...' if len(names) > 4 else ''}"
                     for label, names in (("missing", missing), ("unexpected", unexpected),
                                          ("shape mismatch", wrong)) if names)


def load_checkpoint(directory: str | Path, config_cls: type[C], build: Callable[[C], nn.Module],
                    make_command: str, device: str | torch.device = "cpu") -> tuple[nn.Module, C]:
    """(model in eval mode on `device`, config) of a checkpoint directory.

    Raises CheckpointError naming the directory and `make_command` (how to create it) when the
    directory or a file is missing, config.json does not parse, or model.pt does not fit it.
    """
    directory = Path(directory)
    hint = f"; make it with `{make_command}`"
    model_path, config_path = directory / MODEL_FILE, directory / CONFIG_FILE
    for path in (model_path, config_path):
        if not path.is_file():
            raise CheckpointError(f"no checkpoint at {directory} ({path.name} is missing){hint}")
    try:
        config = config_from_json(config_cls, config_path.read_text())
    except (ValueError, TypeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{config_path}: not a valid {config_cls.__name__} ({err}){hint}") from err
    state = load_weights(model_path, hint)
    model = build(config)
    problems = state_dict_problems(model.state_dict(), state)
    if problems:
        raise CheckpointError(f"{model_path} does not match {config_path.name} ({problems}){hint}")
    model.load_state_dict(state)
    return model.to(device).eval(), config


def read_train_info(directory: str | Path) -> dict:
    """train.json of a checkpoint directory ({} when absent)."""
    path = Path(directory) / TRAIN_FILE
    return json.loads(path.read_text()) if path.is_file() else {}
