"""Each training command runs a few steps on tiny data, writes a full checkpoint and resumes."""
import json

import pytest
import torch

from perception.baselines.dfnet import train as train_dfnet
from perception.baselines.keypose import train as train_keypose
from perception.baselines.spd import train as train_spd
from perception.training.checkpoint import CheckpointError
from tests.perception.baselines.conftest import TINY_DFNET, TINY_KEYPOSE, TINY_SPD

FAST = ["train.log_every=1", "train.val_every=2", "train.checkpoint_every=2", "train.val_batches=1"]


def _argv(data, out, overrides, steps, resume=False):
    argv = ["--data", str(data), "--val-data", str(data), "--out", str(out), "--steps", str(steps), "--workers", "0",
            "--device", "cpu", "--no-progress"]
    for item in [*overrides, *FAST]:
        argv += ["--set", item]
    return argv + (["--resume"] if resume else [])


@pytest.mark.parametrize("module, overrides, data", [(train_dfnet, TINY_DFNET, "depth_frames"),
                                                     (train_spd, TINY_SPD, "crop_shards"),
                                                     (train_keypose, TINY_KEYPOSE, "crop_shards")])
def test_train_checkpoint_and_resume(request, tmp_path, module, overrides, data):
    root = request.getfixturevalue(data)
    out = tmp_path / "run"
    first = module.main(_argv(root, out, overrides, 3))
    assert first["steps"] == 3 and first["finished"]
    for name in ("model.pt", "config.json", "train.json", "loss_log.jsonl", "loss_curve.png", "resume/state.pt"):
        assert (out / name).is_file(), name
    info = json.loads((out / "train.json").read_text())
    assert info["command"].startswith("python -m perception.baselines.") and info["data"]["samples"] > 0
    assert info["final_val"] is not None
    torch.load(out / "model.pt", weights_only=True)
    resumed = module.main(_argv(root, out, overrides, 4, resume=True))
    assert resumed["steps"] == 4 and resumed["samples_seen"] > first["samples_seen"]
    steps = [r["step"] for r in map(json.loads, (out / "loss_log.jsonl").read_text().splitlines())
             if r["kind"] == "train"]
    assert steps == [1, 2, 3, 4]
    with pytest.raises(CheckpointError, match="differs"):
        module.main(_argv(root, out, [*overrides, "train.lr=0.123"], 5, resume=True))
