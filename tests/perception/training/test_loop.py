"""The one training loop: a run killed between checkpoints resumes to the same weights as one
that never stopped, and model-specific hooks reach the log."""
import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import pytest
import torch
from torch import nn

from perception.training.checkpoint import CheckpointError, load_resume_state
from perception.training.config import RunConfig, TrainConfig
from perception.training.loop import ModelTraining, TrainRun, run_training

BATCH, PER_EPOCH = 4, 12         # three batches an epoch: checkpoints every 2 steps fall mid-epoch


@dataclass
class LineConfig(RunConfig, train=partial(TrainConfig, batch_size=BATCH, lr=0.05, log_every=1,
                                          checkpoint_every=2, val_every=2)):
    """A straight-line fit: no `model`, `loss` or `data` sections; `train` is the schedule."""


class Crash(Exception):
    """Stands for a kill -9: nothing runs after it (not a KeyboardInterrupt, which checkpoints)."""


def line_batches(epoch: int, crash_at: tuple[int, int] | None = None):
    """Epoch e's three batches are a function of e alone (y = 3x - 1 plus seeded noise);
    `crash_at` (epoch, batch): the crash comes instead of that batch."""
    g = torch.Generator().manual_seed(epoch)
    for k in range(PER_EPOCH // BATCH):
        if crash_at == (epoch, k):
            raise Crash
        x = torch.randn(BATCH, 1, generator=g)
        yield {"x": x, "y": 3 * x - 1 + 0.1 * torch.randn(BATCH, 1, generator=g)}


def build(run: TrainRun, crash_at: tuple[int, int] | None = None) -> ModelTraining:
    model = nn.Sequential(nn.Linear(1, 8), nn.Dropout(0.3), nn.Linear(8, 1))  # dropout: the global RNG matters
    return ModelTraining(title="line", model=model,
                         loss=lambda m, b: {"total": ((m(b["x"]) - b["y"]) ** 2).mean()},
                         batches=lambda e: line_batches(e, crash_at), samples_per_epoch=PER_EPOCH,
                         curve_terms=("total",), validate=lambda m: {"weight": float(m[2].weight.sum())},
                         before_step=lambda step, total: {"progress": step / total})


def run(out: Path, steps: int, resume: bool = False, config: RunConfig | None = None) -> TrainRun:
    return TrainRun(config=config or LineConfig(name="line"), data=out, out=out, steps=steps, seed=1, resume=resume,
                    progress=False, command=f"test {steps}")


def test_a_run_killed_between_checkpoints_resumes_to_the_uninterrupted_weights(tmp_path):
    whole = run_training(run(tmp_path / "whole", 8), build)
    killed = tmp_path / "killed"
    with pytest.raises(Crash):
        run_training(run(killed, 8), partial(build, crash_at=(1, 2)))  # dies before step 6, epoch 1's 3rd batch
    state = load_resume_state(killed)
    assert (state["step"], state["epoch"], state["position"]) == (4, 1, 1)  # the last checkpoint, mid-epoch
    resumed = run_training(run(killed, 8, resume=True), build)
    assert resumed["steps"] == 8 and resumed["finished"] and resumed["stop_reason"] == "steps"
    a = torch.load(tmp_path / "whole" / "model.pt", weights_only=True)
    b = torch.load(killed / "model.pt", weights_only=True)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert resumed["final_val"] == whole["final_val"] and resumed["final_losses"] == whole["final_losses"]
    lines = [json.loads(line) for line in (killed / "loss_log.jsonl").read_text().splitlines()]
    whole_lines = [json.loads(line) for line in (tmp_path / "whole" / "loss_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in lines if r["kind"] == "train"] == list(range(1, 9))   # steps 5, 6 not twice
    assert [{k: v for k, v in r.items() if k != "time_s"} for r in lines] == \
        [{k: v for k, v in r.items() if k != "time_s"} for r in whole_lines]        # every logged loss the same
    assert [r["progress"] for r in lines if r["kind"] == "train"][:2] == [0.0, 1 / 8]  # before_step's figures
    assert resumed["commands"] == ["test 8", "test 8"]


def test_resume_on_a_finished_run_leaves_it_as_it_was(tmp_path):
    first = run_training(run(tmp_path, 5), build)
    before = {name: (tmp_path / name).read_bytes() for name in ("train.json", "model.pt", "loss_log.jsonl")}
    again = run_training(run(tmp_path, 5, resume=True), build)
    assert again == first and again["final_losses"]
    assert {name: (tmp_path / name).read_bytes() for name in before} == before


def test_resume_refuses_another_config(tmp_path):
    run_training(run(tmp_path, 2), build)
    other = LineConfig(name="line", train=TrainConfig(batch_size=BATCH, lr=0.5, log_every=1, checkpoint_every=2))
    with pytest.raises(CheckpointError, match="differs"):
        run_training(run(tmp_path, 4, resume=True, config=other), build)


def test_a_checkpoint_records_the_render_settings_of_its_training_data(tmp_path):
    from envs.render_settings import read_render_settings

    generator = {"width": 320, "height": 240, "spp": 4, "denoise": True}

    def with_data(run: TrainRun) -> ModelTraining:
        parts = build(run)
        parts.info = {"data": {"generator": generator}}
        return parts
    run_training(run(tmp_path / "new", 2), with_data)
    settings = read_render_settings(tmp_path / "new")
    assert settings["spp"] == 4 and settings["denoise"] is True and settings["image_size"] == [320, 240]
    generator = {"width": 640, "height": 480, "spp": 16}  # data rendered before denoising existed: raw views
    run_training(run(tmp_path / "old", 2), with_data)
    assert read_render_settings(tmp_path / "old")["denoise"] is False
    run_training(run(tmp_path / "none", 2), build)  # no rendered data, no record
    assert read_render_settings(tmp_path / "none") is None
