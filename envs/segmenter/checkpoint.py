"""Reading a segmenter checkpoint directory for inference (docs/design.md §checkpoints):
model.pt, a CPU state_dict of fp32 or fp16 tensors that loads with torch.load(..., weights_only=True),
and config.json, whose `model` section and the `data` section's input normalisation are read.

    net, settings = load_segmenter_net("assets/checkpoints/segmenter")   # SegmenterNet in eval mode
    settings.model.input_width, settings.rgb_mean

The training loop writes these directories (`perception.segmentation.train`). A missing, corrupt
or incompatible directory raises `CheckpointError` naming the path and the command that makes it.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch

from common.errors import CheckpointError
from envs.segmenter.config import SegmenterInput, SegmenterModelConfig
from envs.segmenter.model import SegmenterNet

MODEL_FILE, CONFIG_FILE = "model.pt", "config.json"
MAKE_COMMAND = "python -m perception.segmentation.train (docs/training.md)"
INT8_MARKER = "__int8_export_v1__"
"""Key of an int8 export (`perception.training.export`), which this reader does not unpack."""


def checkpoint_error(message: str) -> CheckpointError:
    """A CheckpointError of `message` that names the command making a segmenter checkpoint."""
    return CheckpointError(f"{message}; make it with `{MAKE_COMMAND}`")


def model_config(section: dict, path: Path) -> SegmenterModelConfig:
    """SegmenterModelConfig from config.json's `model` section (lists become tuples)."""
    names = {f.name for f in dataclasses.fields(SegmenterModelConfig)}
    unknown = sorted(set(section) - names)
    if unknown:
        raise checkpoint_error(f"{path}: unknown model field(s) {unknown}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in section.items()}
    return dataclasses.replace(SegmenterModelConfig(), **values)


def read_settings(directory: Path) -> SegmenterInput:
    """The inference settings of config.json in `directory`."""
    path = directory / CONFIG_FILE
    if not path.is_file():
        raise checkpoint_error(f"no {CONFIG_FILE} in checkpoint directory {directory}")
    try:
        raw = json.loads(path.read_text())
        data = raw.get("data", {})
        return SegmenterInput(model_config(raw.get("model", {}), path),
                              tuple(float(v) for v in data.get("rgb_mean", (0.485, 0.456, 0.406))),
                              tuple(float(v) for v in data.get("rgb_std", (0.229, 0.224, 0.225))))
    except (json.JSONDecodeError, AttributeError, TypeError, ValueError) as err:
        raise checkpoint_error(f"{path}: not a segmenter config ({type(err).__name__}: {err})") from None


def read_state(directory: Path) -> dict[str, torch.Tensor]:
    """model.pt of `directory` as fp32 tensors."""
    path = directory / MODEL_FILE
    if not path.is_file():
        raise checkpoint_error(f"no {MODEL_FILE} in checkpoint directory {directory}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises many types here; its texts suggest unsafe loading
        raise checkpoint_error(f"{path} is corrupt or truncated: not a loadable state_dict ({type(err).__name__})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise checkpoint_error(f"{path} holds a {type(state).__name__}, not a state_dict of tensors")
    if INT8_MARKER in state:
        raise checkpoint_error(f"{path} is an int8 export; the segmenter reads fp32 or fp16 weights")
    return {k: v.float() if v.is_floating_point() else v for k, v in state.items()}


def read_segmenter_checkpoint(directory: str | Path) -> tuple[dict[str, torch.Tensor], SegmenterInput]:
    """(fp32 state_dict, inference settings) of a segmenter checkpoint directory."""
    directory = Path(directory)
    if not directory.is_dir():
        raise checkpoint_error(f"checkpoint directory {directory} does not exist")
    return read_state(directory), read_settings(directory)



def load_segmenter_net(directory: str | Path) -> tuple[SegmenterNet, SegmenterInput]:
    """(network with the checkpoint's weights, in eval mode on the CPU, inference settings)."""
    state, settings = read_segmenter_checkpoint(directory)
    net = SegmenterNet(settings.model)
    try:
        net.load_state_dict(state)
    except RuntimeError as err:  # torch names the missing, unexpected and misshapen tensors
        raise checkpoint_error(f"{Path(directory) / MODEL_FILE} does not match its {CONFIG_FILE} "
                               f"({str(err).splitlines()[-1].strip()})") from None
    return net.eval(), settings
