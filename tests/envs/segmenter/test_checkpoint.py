"""Reading segmenter checkpoints for inference: the shipped one, fp16 storage, and every broken directory."""
import json
import shutil

import numpy as np
import pytest
import torch

from common.errors import CheckpointError
from envs.segmenter.checkpoint import load_segmenter_net
from envs.segmenter.segmenter import DEFAULT_CHECKPOINT, Segmenter


def copy_checkpoint(tmp_path):
    out = tmp_path / "ck"
    out.mkdir()
    for name in ("model.pt", "config.json"):
        shutil.copy(DEFAULT_CHECKPOINT / name, out / name)
    return out


def test_shipped_checkpoint_reads_its_network_and_input_settings():
    net, settings = load_segmenter_net(DEFAULT_CHECKPOINT)
    assert (settings.model.input_width, settings.model.input_height) == (320, 240)
    assert settings.model.channels == (16, 32, 64, 96) and settings.rgb_mean == (0.485, 0.456, 0.406)
    assert not net.training and all(p.dtype == torch.float32 for p in net.parameters())


def test_fp16_weights_are_read_back_as_fp32(tmp_path):
    out = copy_checkpoint(tmp_path)
    state = torch.load(out / "model.pt", weights_only=True)
    torch.save({k: v.half() if v.is_floating_point() else v for k, v in state.items()}, out / "model.pt")
    rgb = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    (c16, _), = Segmenter.load(out).maps([rgb])
    (c32, _), = Segmenter.load(DEFAULT_CHECKPOINT).maps([rgb])
    assert np.abs(c16 - c32).max() < 0.02


@pytest.mark.parametrize("damage, message", [
    ("no_dir", "does not exist"),
    ("no_model", "no model.pt"),
    ("corrupt_model", "corrupt or truncated"),
    ("unknown_field", "unknown model field"),
    ("bad_json", "not a segmenter config"),
    ("other_shape", "does not match its config.json"),
])
def test_broken_checkpoints_name_the_problem_and_the_training_command(tmp_path, damage, message):
    out = copy_checkpoint(tmp_path)
    config = json.loads((out / "config.json").read_text())
    if damage == "no_dir":
        shutil.rmtree(out)
    elif damage == "no_model":
        (out / "model.pt").unlink()
    elif damage == "corrupt_model":
        (out / "model.pt").write_bytes(b"not a pickle")
    elif damage == "unknown_field":
        config["model"]["width"] = 24
        (out / "config.json").write_text(json.dumps(config))
    elif damage == "bad_json":
        (out / "config.json").write_text("{")
    elif damage == "other_shape":
        config["model"]["channels"] = [8, 16, 32, 48]
        (out / "config.json").write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match=message) as err:
        Segmenter.load(out)
    assert "perception.segmentation.train" in str(err.value)
