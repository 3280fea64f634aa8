"""The one base train config: every model's config extends it, and the shipped configs still parse."""
import dataclasses
import inspect
import json

import pytest

from perception.baselines.dfnet.config import DFNetConfig, get_dfnet_config
from perception.baselines.keypose.config import KeyPoseConfig, get_keypose_config
from perception.baselines.spd.config import SPDConfig, get_spd_config
from perception.stereopose.config import StereoPoseConfig, StereoPoseTrainConfig, get_config
from perception.training.checkpoint import CHECKPOINT_ROOT, load_config
from perception.training.config import RunConfig, TrainConfig, apply_overrides, config_to_json, from_dict

CONFIGS = [(StereoPoseConfig, get_config, "stereopose_cpu"), (DFNetConfig, get_dfnet_config, "dfnet"),
           (SPDConfig, get_spd_config, "spd"), (KeyPoseConfig, get_keypose_config, "keypose")]


def _sections(cls):
    yield cls
    for f in dataclasses.fields(cls):
        value = getattr(cls(), f.name)
        if dataclasses.is_dataclass(value):
            yield type(value)


@pytest.mark.parametrize("cls, presets, shipped", CONFIGS)
def test_every_config_extends_the_base_and_each_field_it_declares_has_a_docstring(cls, presets, shipped):
    assert issubclass(cls, RunConfig) and isinstance(cls().train, TrainConfig)
    for name in ("model", "loss", "data", "train"):        # sections declared as class keywords
        assert f"`{name}`" in cls.__doc__, f"{cls.__name__}'s docstring does not say what {name} holds"
    for section in {*_sections(cls), TrainConfig, RunConfig}:
        if section is cls:
            continue
        source = inspect.getsource(section)
        for name in section.__dict__.get("__annotations__", {}):
            line = next(line for line in source.splitlines() if line.strip().startswith(f"{name}:"))
            assert source.split(line, 1)[1].lstrip().startswith('"""'), f"{section.__name__}.{name} lacks a docstring"


def _overlay(default: dict, stored: dict) -> dict:
    """`default` with every value `stored` has (recursively)."""
    return {k: _overlay(v, stored[k]) if isinstance(v, dict) and k in stored else stored.get(k, v)
            for k, v in default.items()}


@pytest.mark.parametrize("cls, presets, shipped", CONFIGS)
def test_shipped_config_json_parses_to_the_same_values(cls, presets, shipped):
    """Every value of the file is kept; a field added after the checkpoint takes the class default."""
    config = load_config(CHECKPOINT_ROOT / shipped, cls)
    stored = json.loads((CHECKPOINT_ROOT / shipped / "config.json").read_text())
    assert json.loads(config_to_json(config)) == _overlay(json.loads(config_to_json(cls())), stored)
    assert cls.from_json(config.to_json()) == config and config.name == "cpu"


def test_section_keywords_become_typed_fields_and_bad_ones_are_refused():
    assert [f.name for f in dataclasses.fields(StereoPoseConfig)] == ["name", "train", "model", "loss", "data"]
    assert StereoPoseConfig().train.steps == 60000 and isinstance(StereoPoseConfig().train, StereoPoseTrainConfig)
    assert StereoPoseConfig().model is not StereoPoseConfig().model               # a fresh section each time
    with pytest.raises(TypeError, match="section 'model' must be a dataclass"):
        @dataclasses.dataclass
        class Bad(RunConfig, model=dict):
            pass


def test_missing_keys_take_the_models_defaults_not_the_base_ones():
    # StereoPose's paper schedule is 60k steps with validation every 2000; the base says 40k / 1000
    partial_train = StereoPoseConfig.from_dict({"train": {"lr": 0.5}})
    assert isinstance(partial_train.train, StereoPoseTrainConfig)
    assert (partial_train.train.lr, partial_train.train.steps, partial_train.train.val_every) == (0.5, 60000, 2000)
    assert DFNetConfig.from_dict({"train": {}}).train == DFNetConfig().train != TrainConfig()
    assert from_dict(TrainConfig, {}) == TrainConfig()


def test_one_override_parser_for_every_config():
    for cls, presets, _ in CONFIGS:
        config = apply_overrides(presets("cpu"), ["train.lr=0.25", "train.lr_milestones=[0.5]"])
        assert config.train.lr == 0.25 and config.train.lr_milestones == (0.5,)
        for bad in ("train.nope=1", "lr=1", "train.lr", "name.x=1", "train.steps=1.5"):
            with pytest.raises(ValueError):
                apply_overrides(config, [bad])
