"""Checkpoints (DESIGN §10): a directory with model.pt (state_dict only), config.json, train.json.

    save_checkpoint("assets/checkpoints/stereopose_cpu", model, {"steps": 3000, ...})
    model = load_model("assets/checkpoints/stereopose_cpu", device="cpu")

`model.pt` loads with torch.load(path, weights_only=True). Training state for --resume (optimizer,
schedule, step) lives apart in `resume/state.pt`, which is not part of the shipped checkpoint.
"""
from __future__ import annotations

import json
from pathlib import Path

import torch

from assets.atomic import atomic_write
from perception.api import CheckpointError
from perception.stereopose.config import StereoPoseConfig
from perception.stereopose.model import StereoPoseNet

MODEL_FILE, CONFIG_FILE, TRAIN_FILE = "model.pt", "config.json", "train.json"
RESUME_FILE = Path("resume") / "state.pt"


def load_weights(path: Path, hint: str = "") -> dict[str, torch.Tensor]:
    """A state_dict file loaded with weights_only=True on the CPU.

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
    return state



def save_checkpoint(directory: str | Path, model: StereoPoseNet, train_info: dict | None = None) -> Path:
    """Write model.pt (CPU state_dict), config.json and train.json (if given) atomically."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    atomic_write(directory / MODEL_FILE, lambda p: torch.save(state, p))
    atomic_write(directory / CONFIG_FILE, lambda p: p.write_text(model.config.to_json()))
    if train_info is not None:
        atomic_write(directory / TRAIN_FILE, lambda p: p.write_text(json.dumps(train_info, indent=2)))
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
    return load_weights(path)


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
    atomic_write(path, lambda p: torch.save(state, p))
    return path


def load_resume_state(directory: str | Path) -> dict:
    """The training state written by `save_resume_state`; CheckpointError when absent."""
    path = Path(directory) / RESUME_FILE
    if not path.is_file():
        raise CheckpointError(f"cannot resume: no training state at {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a state cut short by a kill mid-write of an older version, or foreign bytes
        raise CheckpointError(f"cannot resume: {path} is corrupt or truncated ({type(err).__name__}); "
                              "delete it to start over") from None
