"""Fixtures: a tiny StereoPose config and synthetic shard directories (see synthetic_shards.py)."""
import pytest

from perception.stereopose.config import apply_overrides, get_config
from tests.perception.stereopose.synthetic_shards import write_shard_dir

TINY = ["model.crop_size=32", "model.backbone_width=8", "model.backbone_stride=8", "model.psp_channels=32",
        "model.decoder_channels=[16,16]", "model.feature_stride=4", "model.feature_channels=16",
        "model.attention_channels=8", "model.n_prior_points=64", "model.n_sample_points=64",
        "model.local_dim=16", "model.global_dim=32", "model.head_hidden=[32,32]",
        "train.batch_size=4", "train.workers=0", "train.log_every=2", "train.checkpoint_every=3",
        "train.val_every=3", "train.val_batches=1"]


def tiny_config(*overrides: str):
    """A seconds-fast config on 32 px crops (plus extra 'section.field=value' overrides)."""
    return apply_overrides(get_config("cpu"), TINY + list(overrides))


@pytest.fixture
def tiny():
    return tiny_config()


@pytest.fixture(scope="session")
def shard_dir(tmp_path_factory):
    """12 synthetic samples, 32 px crops, in 3 shards of 4."""
    return write_shard_dir(tmp_path_factory.mktemp("shards") / "train", n_samples=12, per_shard=4, crop_size=32)
