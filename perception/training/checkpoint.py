"""Checkpoint directories (docs/design.md §checkpoints) of every network: model.pt, config.json, train.json.

    save_checkpoint(out, model, config, {"command": ..., "data": ...})
    model, config = load_checkpoint(out, DFNetConfig, lambda c: DFNet(c.model), make_command="python -m ...")

`model.pt` is a CPU state_dict that loads with torch.load(path, weights_only=True), or its int8
export (`perception.training.export`, read back as fp32 by `load_weights`); config.json
is the dataclass config (`perception.training.config`). A missing, corrupt or incompatible
checkpoint raises `CheckpointError` naming the path (and the command that makes it, when given).
The training state for --resume (optimizer, step, ...) lives apart in `resume/state.pt`, which is
not part of what ships.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable, TypeVar

import torch
from torch import nn

from common.atomic import atomic_write, atomic_write_text
from perception.api import CheckpointError
from perception.training.config import config_from_json, config_to_json
from perception.training.export import unpack_state_dict

MODEL_FILE, CONFIG_FILE, TRAIN_FILE = "model.pt", "config.json", "train.json"
RESUME_FILE = Path("resume") / "state.pt"
CHECKPOINT_ROOT = Path(__file__).resolve().parents[2] / "assets" / "checkpoints"
"""Where shipped checkpoints live: assets/checkpoints/<name>/."""

C = TypeVar("C")

__all__ = ["MODEL_FILE", "CONFIG_FILE", "TRAIN_FILE", "RESUME_FILE", "CHECKPOINT_ROOT", "CheckpointError",
           "save_checkpoint", "load_weights", "load_state_dict", "load_config", "load_checkpoint",
           "state_dict_problems", "read_train_info", "save_resume_state", "load_resume_state"]


def save_checkpoint(directory: str | Path, model: nn.Module, config, train_info: dict | None = None) -> Path:
    """Write model.pt (CPU state_dict), config.json and train.json (if given), each atomically."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    atomic_write(directory / MODEL_FILE, lambda p: torch.save(state, p))
    atomic_write_text(directory / CONFIG_FILE, config_to_json(config))
    if train_info is not None:
        atomic_write_text(directory / TRAIN_FILE, json.dumps(train_info, indent=2))
    return directory


def load_weights(path: Path, hint: str = "") -> dict[str, torch.Tensor]:
    """A state_dict file loaded with weights_only=True on the CPU (an int8 export comes back as fp32).

    CheckpointError (naming `path`, then `hint`) when the file is truncated, random bytes, a
    pickle of something other than tensors, or not a dict of tensors.
    """
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises many types here; its texts suggest unsafe loading
        raise CheckpointError(f"{path} is corrupt or truncated: not a loadable state_dict "
                              f"({type(err).__name__}){hint}") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"{path} holds a {type(state).__name__}, not a state_dict of tensors{hint}")
    return unpack_state_dict(state)


def _hint(make_command: str) -> str:
    return f"; make it with `{make_command}`" if make_command else ""


def load_state_dict(directory: str | Path, make_command: str = "") -> dict[str, torch.Tensor]:
    """model.pt of a checkpoint directory, loaded with weights_only=True on the CPU."""
    directory, hint = Path(directory), _hint(make_command)
    if not directory.is_dir():
        raise CheckpointError(f"checkpoint directory {directory} does not exist{hint}")
    path = directory / MODEL_FILE
    if not path.is_file():
        raise CheckpointError(f"no {MODEL_FILE} in checkpoint directory {directory}{hint}")
    return load_weights(path, hint)


def load_config(directory: str | Path, config_cls: type[C], make_command: str = "") -> C:
    """The `config_cls` stored in a checkpoint directory's config.json."""
    path, hint = Path(directory) / CONFIG_FILE, _hint(make_command)
    if not path.is_file():
        raise CheckpointError(f"no {CONFIG_FILE} in checkpoint directory {directory}{hint}")
    try:
        return config_from_json(config_cls, path.read_text())
    except (ValueError, TypeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: not a valid {config_cls.__name__} ({err}){hint}") from err


def state_dict_problems(expected: dict[str, torch.Tensor], state: dict[str, torch.Tensor]) -> str:
    """'' when `state` fits `expected` (same names and shapes), else a short description."""
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    wrong = sorted(k for k in set(expected) & set(state) if expected[k].shape != state[k].shape)
    return "; ".join(f"{label}: {names[:4]}{' ...' if len(names) > 4 else ''}"
                     for label, names in (("missing", missing), ("unexpected", unexpected),
                                          ("shape mismatch", wrong)) if names)


def load_checkpoint(directory: str | Path, config_cls: type[C], build: Callable[[C], nn.Module],
                    make_command: str = "", device: str | torch.device = "cpu") -> tuple[nn.Module, C]:
    """(model in eval mode on `device`, config) of a checkpoint directory.

    Raises CheckpointError naming the directory and `make_command` (how to create it) when the
    directory or a file is missing, config.json does not parse, or model.pt does not fit it.
    """
    directory = Path(directory)
    state = load_state_dict(directory, make_command)
    config = load_config(directory, config_cls, make_command)
    model = build(config)
    problems = state_dict_problems(model.state_dict(), state)
    if problems:
        raise CheckpointError(f"{directory / MODEL_FILE} does not match {CONFIG_FILE} ({problems})"
                              f"{_hint(make_command)}")
    model.load_state_dict(state)
    return model.to(device).eval(), config


def weights_digest(directory: str | Path) -> str:
    """The first 16 hex digits of the SHA-256 of `directory`/model.pt: names exactly these weights."""
    return hashlib.sha256((Path(directory) / "model.pt").read_bytes()).hexdigest()[:16]


def read_train_info(directory: str | Path) -> dict:
    """train.json of a checkpoint directory ({} when absent)."""
    path = Path(directory) / TRAIN_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def save_resume_state(directory: str | Path, state: dict) -> Path:
    """Write the training state (optimizer, step, ...) for --resume, atomically."""
    path = Path(directory) / RESUME_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda p: torch.save(state, p))
    return path


def load_resume_state(directory: str | Path) -> dict:
    """The training state written by `save_resume_state`; CheckpointError when absent or corrupt."""
    path = Path(directory) / RESUME_FILE
    if not path.is_file():
        raise CheckpointError(f"cannot resume: no training state at {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a state cut short by a kill mid-write of an older version, or foreign bytes
        raise CheckpointError(f"cannot resume: {path} is corrupt or truncated ({type(err).__name__}); "
                              "delete it to start over") from None
