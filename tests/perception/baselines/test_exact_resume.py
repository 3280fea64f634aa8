"""Every baseline training command resumes exactly after a kill -9 (see tests/perception/training/kill_resume.py)."""
import json

import pytest

from tests.perception.baselines.conftest import TINY_DFNET, TINY_KEYPOSE, TINY_SPD
from tests.perception.training.kill_resume import check_kill_and_resume

FAST = ["train.log_every=1", "train.val_every=2", "train.val_batches=1", "train.workers=0"]


@pytest.mark.slow  # three training processes each
@pytest.mark.parametrize("module, overrides, data", [
    ("perception.baselines.keypose.train", TINY_KEYPOSE, "crop_shards"),
    ("perception.baselines.spd.train", TINY_SPD, "crop_shards"),
    ("perception.baselines.dfnet.train", TINY_DFNET, "depth_frames")])
def test_a_training_command_killed_mid_epoch_resumes_bit_identically(request, tmp_path, module, overrides, data):
    root = request.getfixturevalue(data)
    argv = ["--data", str(root), "--val-data", str(root)] + [a for item in [*overrides, *FAST] for a in ("--set", item)]
    samples = sum(shard["samples"] for shard in json.loads((root / "manifest.json").read_text())["shards"])
    batch = int(next(item for item in overrides if item.startswith("train.batch_size=")).split("=")[1])
    check_kill_and_resume(tmp_path, module, argv, samples, batch)
