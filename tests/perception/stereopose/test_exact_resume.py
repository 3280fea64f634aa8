"""StereoPose's training command resumes exactly after a kill -9 (see tests/perception/training/kill_resume.py)."""
import pytest

from perception.stereopose.data import ShardDataset
from tests.perception.stereopose.conftest import TINY, tiny_config
from tests.perception.training.kill_resume import check_kill_and_resume


@pytest.mark.slow  # three training processes
def test_stereopose_training_killed_mid_epoch_resumes_bit_identically(tmp_path, shard_dir):
    argv = ["--config", "cpu", "--data", str(shard_dir), "--val-data", str(shard_dir), "--seed", "0",
            *[a for item in TINY for a in ("--set", item)]]
    check_kill_and_resume(tmp_path, "perception.stereopose.train", argv, samples=12, batch_size=4)


@pytest.mark.slow  # three training processes
def test_training_on_the_mugs_alone_resumes_bit_identically(tmp_path, shard_dir):
    """With data.categories the epochs are the mug samples alone, still a function of the epoch."""
    mugs = ShardDataset(shard_dir, tiny_config('data.categories=["mug"]')).manifest.samples
    argv = ["--config", "cpu", "--data", str(shard_dir), "--seed", "0",
            *[a for item in [*TINY, 'data.categories=["mug"]'] for a in ("--set", item)]]
    check_kill_and_resume(tmp_path, "perception.stereopose.train", argv, samples=mugs, batch_size=4)
