"""Tiny data, configs and random-weight checkpoints shared by the baseline tests."""
from __future__ import annotations

from pathlib import Path

import pytest

from perception.training.config import apply_overrides
from perception.baselines.dfnet.config import get_dfnet_config
from perception.baselines.keypose.config import get_keypose_config
from perception.baselines.sgpa.config import get_sgpa_config
from perception.baselines.spd.config import get_spd_config

CROP_DATA = dict(split="train", seed=5, crop_size=32, width=160, height=120, fx=150.0, spp=2, num_objects=(2, 3),
                 min_pixels=40, scenes_per_shard=2, instances=1)
FRAME_DATA = dict(split="train", seed=2, width=160, height=120, fx=150.0, spp=2, num_objects=(2, 3), out_width=80,
                  out_height=60, scenes_per_shard=2, instances=1)

TINY_DFNET = ["model.channels=[8,16,16]", "model.growth=4", "model.layers=2", "train.batch_size=2",
              "data.train_crop=[32,32]"]
TINY_SPD = ["model.crop_size=32", "model.backbone_width=8", "model.backbone_stride=16", "model.psp_channels=32",
            "model.decoder_channels=[16,16]", "model.n_points=64", "model.n_prior_points=64", "model.local_dim=16",
            "model.global_dim=32", "model.head_hidden=[32,32]", "data.min_points=8", "train.batch_size=4"]
TINY_SGPA = [*TINY_SPD, "model.attention_dim=16", "model.attention_heads=4", "model.adaptor_hidden=16",
             "model.structure_points=8"]
TINY_KEYPOSE = ["model.crop_size=32", "model.width=8", "model.dilations=[1,2]", "model.head_channels=8",
                "train.batch_size=4"]


def tiny_dfnet_config():
    return apply_overrides(get_dfnet_config("cpu"), TINY_DFNET)


def tiny_spd_config():
    return apply_overrides(get_spd_config("cpu"), TINY_SPD)


def tiny_sgpa_config(structure_points: int = 8):
    return apply_overrides(get_sgpa_config("cpu"), [*TINY_SGPA, f"model.structure_points={structure_points}"])


def tiny_keypose_config():
    return apply_overrides(get_keypose_config("cpu"), TINY_KEYPOSE)


@pytest.fixture(scope="session")
def crop_shards(tmp_path_factory) -> Path:
    """Crop shards (with left_depth) of 3 tiny scenes, made by the lead's generator."""
    from perception.stereopose.datagen import generate
    from perception.stereopose.crop_samples import DatagenConfig

    out = tmp_path_factory.mktemp("crop_shards")
    generate(DatagenConfig(**CROP_DATA), scenes=3, out=out)
    return out


@pytest.fixture(scope="session")
def depth_frames(tmp_path_factory) -> Path:
    """Depth-completion shards of 3 tiny frames (160 x 120 sensor, stored 80 x 60)."""
    from perception.baselines.dfnet.datagen import generate
    from perception.baselines.dfnet.frames import FrameConfig

    out = tmp_path_factory.mktemp("depth_frames")
    generate(FrameConfig(**FRAME_DATA), scenes=3, out=out, progress=False)
    return out


@pytest.fixture(scope="session")
def env_step():
    """(obs dict, info) of a small env scene with ground-truth maps."""
    import gymnasium as gym

    env = gym.make("envs:TransparentGrasp-v0", image_size=[160, 120], spp=2, num_objects=[2, 3],
                   ground_truth_maps=True)
    obs, info = env.reset(seed=4)
    env.close()
    return obs, info


@pytest.fixture(scope="session")
def tiny_checkpoints(tmp_path_factory, crop_shards) -> dict[str, Path]:
    """Random-weight checkpoints of the tiny configs: {'dfnet', 'spd', 'keypose'} -> directory."""
    import torch

    from perception.training.checkpoint import save_checkpoint
    from perception.baselines.dfnet.model import DFNet
    from perception.baselines.spd.model import SPDNet
    from perception.baselines.keypose.train import keypose_model

    root = tmp_path_factory.mktemp("checkpoints")
    torch.manual_seed(0)
    out = {}
    for name, config, model in (("dfnet", tiny_dfnet_config(), lambda c: DFNet(c.model)),
                                ("spd", tiny_spd_config(), lambda c: SPDNet(c.model)),
                                ("keypose", tiny_keypose_config(), lambda c: keypose_model(c, "train", 1))):
        out[name] = save_checkpoint(root / name, model(config), config, {"command": "tests"})
    return out
