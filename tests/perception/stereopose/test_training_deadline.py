"""The training loop stops on a wall-clock limit, checkpointed and resumable."""
import json

import pytest

from perception.stereopose.train import main as train_main
from tests.perception.stereopose.conftest import TINY


def cli(data, out, *extra):
    return ["--config", "cpu", "--data", str(data), "--out", str(out), "--no-progress",
            *[a for item in TINY for a in ("--set", item)], *extra]


def test_training_stops_at_the_time_limit_and_checkpoints(tmp_path, shard_dir):
    out = tmp_path / "run"
    # 100000 tiny steps would take hours; the limit must end the run after about a second
    result = train_main(cli(shard_dir, out, "--steps", "100000", "--max-minutes", str(1.5 / 60)))
    assert 1 <= result["steps"] < 100000
    assert not result["finished"] and result["stop_reason"] == "time limit"
    stored = json.loads((out / "train.json").read_text())
    assert stored["steps"] == result["steps"] and stored["stop_reason"] == "time limit"
    assert (out / "model.pt").is_file() and (out / "loss_curve.png").is_file()
    logged = [json.loads(line) for line in (out / "loss_log.jsonl").read_text().splitlines()]
    assert logged[-1]["kind"] == "train" and logged[-1]["step"] == result["steps"]  # the last interval is logged
    resumed = train_main(cli(shard_dir, out, "--steps", str(result["steps"] + 2), "--resume"))
    assert resumed["steps"] == result["steps"] + 2 and resumed["finished"] and resumed["stop_reason"] == "steps"


def test_max_minutes_must_be_positive(tmp_path, shard_dir, capsys):
    with pytest.raises(SystemExit):
        train_main(cli(shard_dir, tmp_path / "bad", "--steps", "2", "--max-minutes", "0"))
    assert "--max-minutes must be > 0" in capsys.readouterr().err
