"""The check every training command passes: killed with -9 between two checkpoints that do not
fall on an epoch boundary, then resumed, it ends with the weights and train.json losses of an
uninterrupted run, bit for bit; resuming the finished run changes nothing."""
import json
import math
import subprocess
import sys
from pathlib import Path

import torch

from perception.training.checkpoint import load_resume_state

ROOT = Path(__file__).resolve().parents[3]


def _train(module: str, argv: list[str], kill_step: int | None = None) -> subprocess.CompletedProcess:
    prefix = ["-m", module] if kill_step is None else ["-m", "tests.perception.training.kill_at_step", module,
                                                        str(kill_step)]
    return subprocess.run([sys.executable, *prefix, *argv], cwd=ROOT, capture_output=True, text=True)


def check_kill_and_resume(tmp_path: Path, module: str, argv: list[str], samples: int, batch_size: int) -> None:
    """`argv`: the command's data and config options (no --out, --steps, --resume)."""
    every = math.ceil(samples / batch_size) + 1  # the first checkpoint: one batch into the second epoch
    steps = every + 3
    common = [*argv, "--steps", str(steps), "--set", f"train.checkpoint_every={every}", "--threads", "1",
              "--device", "cpu", "--no-progress"]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert _train(module, [*common, "--out", str(whole)]).returncode == 0
    dead = _train(module, [*common, "--out", str(killed)], kill_step=every + 1)  # dies before step every + 2
    assert dead.returncode == -9, dead.stderr
    state = load_resume_state(killed)
    assert state["step"] == every and state["epoch"] >= 1 and state["position"] > 0  # mid-epoch, not the end
    resumed = _train(module, [*common, "--out", str(killed), "--resume"])
    assert resumed.returncode == 0, resumed.stderr
    a = torch.load(whole / "model.pt", weights_only=True)
    b = torch.load(killed / "model.pt", weights_only=True)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    record = lambda d: json.loads((d / "train.json").read_text())  # noqa: E731
    assert record(killed)["final_losses"] == record(whole)["final_losses"]
    assert record(killed)["samples_seen"] == record(whole)["samples_seen"]
    finished = (killed / "train.json").read_bytes()
    assert _train(module, [*common, "--out", str(killed), "--resume"]).returncode == 0
    assert (killed / "train.json").read_bytes() == finished
