import json

import pytest
import torch

from perception.training.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from perception.training.config import apply_overrides, config_from_json, config_to_json
from perception.baselines.dfnet.model import DFNet
from perception.baselines.dfnet.config import DFNetConfig
from perception.baselines.keypose.config import KeyPoseConfig
from perception.baselines.keypose.model import KeyPoseNet
from perception.baselines.spd.config import SPDConfig
from perception.baselines.spd.model import SPDNet
from tests.perception.baselines.conftest import tiny_dfnet_config, tiny_keypose_config, tiny_spd_config

CASES = [(tiny_dfnet_config, DFNetConfig, lambda c: DFNet(c.model)),
         (tiny_spd_config, SPDConfig, lambda c: SPDNet(c.model)),
         (tiny_keypose_config, KeyPoseConfig, lambda c: KeyPoseNet(c.model))]


@pytest.mark.parametrize("make_config, cls, build", CASES)
def test_save_load_is_bit_identical_with_weights_only(tmp_path, make_config, cls, build):
    torch.manual_seed(3)
    config = make_config()
    model = build(config)
    with torch.no_grad():                                  # make the BN statistics non-trivial
        for name, buffer in model.named_buffers():
            if buffer.dtype.is_floating_point:
                buffer.add_(torch.rand_like(buffer))
    save_checkpoint(tmp_path, model, config, {"command": "test"})
    raw = torch.load(tmp_path / "model.pt", weights_only=True)
    loaded, loaded_config = load_checkpoint(tmp_path, cls, build, "make it")
    assert loaded_config == config and not loaded.training
    for key, value in model.state_dict().items():
        assert torch.equal(raw[key], value) and torch.equal(loaded.state_dict()[key], value), key
    assert json.loads((tmp_path / "train.json").read_text())["command"] == "test"


def test_missing_or_incompatible_checkpoints_name_the_path_and_the_command(tmp_path):
    build = lambda c: SPDNet(c.model)  # noqa: E731
    with pytest.raises(CheckpointError, match=f"{tmp_path / 'nowhere'}.*python -m the.command"):
        load_checkpoint(tmp_path / "nowhere", SPDConfig, build, "python -m the.command")
    config = tiny_spd_config()
    save_checkpoint(tmp_path, SPDNet(config.model), config)
    other = apply_overrides(config, ["model.global_dim=48"])
    (tmp_path / "config.json").write_text(config_to_json(other))
    with pytest.raises(CheckpointError, match="does not match.*make it"):
        load_checkpoint(tmp_path, SPDConfig, build, "make it")
    (tmp_path / "config.json").write_text('{"model": {"no_such_field": 1}}')
    with pytest.raises(CheckpointError, match="not a valid SPDConfig"):
        load_checkpoint(tmp_path, SPDConfig, build, "make it")


def test_config_json_round_trip_and_strict_overrides():
    config = tiny_keypose_config()
    assert config_from_json(KeyPoseConfig, config_to_json(config)) == config
    assert apply_overrides(config, ["train.lr=0.5"]).train.lr == 0.5
    for bad in ("train.nope=1", "lr=1", "train.lr"):
        with pytest.raises(ValueError):
            apply_overrides(config, [bad])
    with pytest.raises(ValueError):
        apply_overrides(config, ["train.steps=\"many\""])
