"""Truncated or random model.pt files are CheckpointErrors with a plain message, in every loader."""
import os
import shutil
from pathlib import Path

import pytest
import torch

from perception import CheckpointError
from perception.training.checkpoint import load_checkpoint, save_checkpoint
from perception.baselines.spd.config import SPDConfig
from perception.baselines.spd.model import SPDNet
from perception.stereopose.checkpoint import load_model
from tests.perception.baselines.conftest import tiny_spd_config

SHIPPED = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / "stereopose_cpu"


def _damage(path: Path, how: str) -> None:
    if how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 3])
    elif how == "random":
        path.write_bytes(os.urandom(4096))
    else:  # a pickle of something that is not a state_dict
        torch.save([1, 2, 3], path)


@pytest.mark.parametrize("how", ["truncated", "random", "not_a_state_dict"])
def test_stereopose_loader(tmp_path, how):
    shutil.copytree(SHIPPED, tmp_path / "ckpt", ignore=shutil.ignore_patterns("resume"))
    _damage(tmp_path / "ckpt" / "model.pt", how)
    with pytest.raises(CheckpointError, match="model.pt") as err:
        load_model(tmp_path / "ckpt")
    assert "weights_only=False" not in str(err.value)


@pytest.mark.parametrize("how", ["truncated", "random", "not_a_state_dict"])
def test_baseline_loader(tmp_path, how):
    config = tiny_spd_config()
    save_checkpoint(tmp_path, SPDNet(config.model), config)
    _damage(tmp_path / "model.pt", how)
    with pytest.raises(CheckpointError, match="model.pt.*make it with `train me`") as err:
        load_checkpoint(tmp_path, SPDConfig, lambda c: SPDNet(c.model), "train me")
    assert "weights_only=False" not in str(err.value)
