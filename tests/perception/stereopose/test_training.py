import json
import subprocess
import sys

import pytest
import torch

from studies.stereopose import nocs_error
from perception.stereopose.checkpoint import CheckpointError, load_model, save_checkpoint
from perception.stereopose.data import ShardDataset, collate
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet
from perception.stereopose.train import main as train_main
from perception.stereopose.training_task import epipolar_scale, learning_rate
from tests.perception.stereopose.conftest import TINY, tiny_config


def tiny_cli(data, out, *extra):
    return ["--config", "cpu", "--data", str(data), "--out", str(out), "--no-progress", "--seed", "0",
            *[a for item in TINY for a in ("--set", item)], *extra]


def test_a_few_steps_lower_the_total_loss(shard_dir, tiny):
    torch.manual_seed(0)
    net = StereoPoseNet(tiny)
    loss_fn = StereoPoseLoss(tiny.loss, tiny.model.crop_size)
    batch = collate(list(ShardDataset(shard_dir, tiny, seed=0, max_samples=4)))
    optim = torch.optim.Adam(net.parameters(), lr=3e-3)
    totals = []
    for _ in range(30):
        terms = loss_fn(net.forward_batch(batch), batch)
        optim.zero_grad()
        terms["total"].backward()
        optim.step()
        totals.append(float(terms["total"].detach()))
    assert totals[-1] < 0.8 * totals[0] and totals[-1] < min(totals[:5]), totals


def test_checkpoint_round_trips_bit_identically(tmp_path, tiny, shard_dir):
    torch.manual_seed(1)
    net = StereoPoseNet(tiny)
    batch = collate(list(ShardDataset(shard_dir, tiny, seed=0, max_samples=2)))
    net.forward_batch(batch)          # update BN running stats so buffers are not trivial
    save_checkpoint(tmp_path / "ckpt", net, {"steps": 0})
    state = torch.load(tmp_path / "ckpt" / "model.pt", weights_only=True)
    assert set(state) == set(net.state_dict())
    assert all(torch.equal(state[k], v) for k, v in net.state_dict().items())
    loaded = load_model(tmp_path / "ckpt", "cpu")
    net.eval()
    with torch.no_grad():
        a, b = net.forward_batch(batch), loaded.forward_batch(batch)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert loaded.config == tiny and not loaded.training


def test_load_model_names_what_is_wrong(tmp_path, tiny):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_model(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="no model.pt"):
        load_model(tmp_path / "empty")
    save_checkpoint(tmp_path / "ckpt", StereoPoseNet(tiny))
    config = json.loads((tmp_path / "ckpt" / "config.json").read_text())
    config["model"]["backbone_width"] = 16
    (tmp_path / "ckpt" / "config.json").write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match="shape mismatch"):
        load_model(tmp_path / "ckpt")
    config["model"]["back_view"] = False
    config["model"]["backbone_width"] = 8
    (tmp_path / "ckpt" / "config.json").write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match="unexpected"):
        load_model(tmp_path / "ckpt")


def test_learning_rate_steps_down_at_the_milestones():
    train = tiny_config().train
    lrs = [learning_rate(s, 100, train) for s in (0, 59, 60, 84, 85, 99)]
    assert lrs == pytest.approx([train.lr, train.lr, train.lr * train.lr_gamma, train.lr * train.lr_gamma,
                                 train.lr * train.lr_gamma ** 2, train.lr * train.lr_gamma ** 2])


def test_epipolar_weight_warms_up_then_ramps_to_full(shard_dir, tiny):
    train = tiny_config("train.epipolar_start=0.2", "train.epipolar_ramp=0.1").train
    scales = [epipolar_scale(s, 100, train) for s in (0, 19, 20, 24, 29, 50)]
    assert scales[:2] == [0.0, 0.0] and 0 < scales[2] < scales[3] < 1 and scales[4:] == [1.0, 1.0]
    net = StereoPoseNet(tiny)
    batch = collate(list(ShardDataset(shard_dir, tiny, seed=0, max_samples=2)))
    loss_fn = StereoPoseLoss(tiny.loss, tiny.model.crop_size)
    out = net.forward_batch(batch)
    full = loss_fn(out, batch)
    loss_fn.epipolar_scale = 0.0
    cold = loss_fn(out, batch)
    assert torch.allclose(full["total"] - cold["total"], 0.01 * full["epipolar"])
    assert not cold["epipolar"].requires_grad


def test_training_command_writes_a_checkpoint_resumes_and_evaluates(tmp_path, shard_dir):
    out = tmp_path / "run"
    first = train_main(tiny_cli(shard_dir, out, "--steps", "4", "--val-data", str(shard_dir)))
    assert first["steps"] == 4 and first["finished"]
    for name in ("model.pt", "config.json", "train.json", "loss_log.jsonl", "loss_curve.png", "resume/state.pt"):
        assert (out / name).is_file(), name
    record = json.loads((out / "train.json").read_text())
    assert record["data"]["samples"] == 12 and "perception.stereopose.train" in record["command"]
    assert set(record["final_losses"]) >= {"total", "nocs", "chamfer", "epipolar", "entropy", "deform"}
    assert (out / "model.pt").stat().st_size < 25e6
    resumed = train_main(tiny_cli(shard_dir, out, "--steps", "6", "--resume"))
    assert resumed["steps"] == 6 and resumed["samples_seen"] == 24
    assert len(resumed["commands"]) == 2 and "--resume" in resumed["commands"][1]
    steps = [r["step"] for r in map(json.loads, (out / "loss_log.jsonl").read_text().splitlines())
             if r["kind"] == "train"]
    assert steps == [2, 4, 6]
    with pytest.raises(CheckpointError, match="differs"):
        train_main(tiny_cli(shard_dir, out, "--steps", "8", "--resume", "--no-back-view"))
    result = nocs_error.main(["--checkpoint", str(out), "--data", str(shard_dir), "--batch-size", "4"])
    assert result["samples"] == 12
    assert set(result["maps"]) == {"left_front", "left_back", "right_front", "right_back"}
    assert 0 < result["front_l1"] < 3 and json.loads((out / "nocs_eval.json").read_text())["samples"] == 12


def test_ablation_run_without_back_view_evaluates_front_maps_only(tmp_path, shard_dir):
    out = tmp_path / "front_only"
    train_main(tiny_cli(shard_dir, out, "--steps", "2", "--no-back-view", "--no-epipolar-loss"))
    result = nocs_error.main(["--checkpoint", str(out), "--data", str(shard_dir)])
    assert set(result["maps"]) == {"left_front", "right_front"} and "back_l1" not in result


def test_module_entry_point_runs():
    done = subprocess.run([sys.executable, "-m", "perception.stereopose.train", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "--no-parallax-attention" in done.stdout
