"""train.json's lineage: a warm start carries its ancestor's stages, a resume keeps them, and
snapshots keep copies of the checkpoint on the way."""
import hashlib
import subprocess
from dataclasses import replace

import torch

from perception.training.lineage import checkpoint_lineage, samples_seen_total
from perception.training.loop import TrainRun, describe_init, run_training
from tests.perception.training.test_loop import BATCH, LineConfig, build, run


def test_a_warm_start_lists_its_ancestors_stages_then_its_own(tmp_path):
    first = run_training(run(tmp_path / "first", 6), build)
    assert [s["steps"] for s in first["lineage"]] == [6] and first["samples_seen_total"] == 6 * BATCH
    second = TrainRun(config=LineConfig(name="line"), data=tmp_path, out=tmp_path / "second", steps=4, seed=2,
                      progress=False, command="second", init=tmp_path / "first")
    record = run_training(second, build)
    assert [(s["command"], s["steps"], s["batch_size"]) for s in record["lineage"]] == \
        [("test 6", 6, BATCH), ("second", 4, BATCH)]
    digest = hashlib.sha256((tmp_path / "first" / "model.pt").read_bytes()).hexdigest()[:16]
    assert record["lineage"][1]["init"] == f"{tmp_path / 'first'} (model.pt sha256 {digest})"
    assert record["samples_seen_total"] == 10 * BATCH == samples_seen_total(checkpoint_lineage(tmp_path / "second"))


def test_a_resumed_warm_start_keeps_the_earlier_stages_once(tmp_path):
    run_training(run(tmp_path / "first", 4), build)
    stage = TrainRun(config=LineConfig(name="line"), data=tmp_path, out=tmp_path / "second", steps=3, seed=2,
                     progress=False, command="second", init=tmp_path / "first")
    run_training(stage, build)
    longer = run_training(replace(stage, steps=6, resume=True, command="second again"), build)
    assert [s["steps"] for s in longer["lineage"]] == [4, 6]
    assert longer["samples_seen_total"] == 10 * BATCH


def test_an_ancestor_without_train_json_is_marked_unknown(tmp_path):
    assert checkpoint_lineage(tmp_path)[0]["unknown"] is True


def test_snapshots_keep_the_weights_of_every_interval(tmp_path):
    config = LineConfig(name="line")
    config.train.snapshot_every = 3
    record = run_training(run(tmp_path, 7, config=config), build)
    snapshots = sorted(p.name for p in (tmp_path / "snapshots").iterdir())
    assert snapshots == ["step-000003", "step-000006"]
    six = torch.load(tmp_path / "snapshots" / "step-000006" / "model.pt", weights_only=True)
    final = torch.load(tmp_path / "model.pt", weights_only=True)
    assert not all(torch.equal(six[k], final[k]) for k in final)   # step 6's weights, not the last ones
    assert record["steps"] == 7 and checkpoint_lineage(tmp_path / "snapshots" / "step-000006")[0]["steps"] == 6


def test_a_warm_start_from_a_committed_checkpoint_names_its_commit_until_it_changes(tmp_path):
    run_training(run(tmp_path / "ckpt", 2), build)
    git = lambda *args: subprocess.run(["git", "-C", str(tmp_path), *args], capture_output=True, text=True,  # noqa: E731
                                       check=True).stdout.strip()
    git("init", "-q")
    git("add", "ckpt")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "checkpoint")
    assert describe_init(tmp_path / "ckpt") == f"{tmp_path / 'ckpt'} at commit {git('log', '-1', '--format=%h')}"
    (tmp_path / "ckpt" / "model.pt").write_bytes(b"retrained")
    assert describe_init(tmp_path / "ckpt").endswith(f"(model.pt sha256 {hashlib.sha256(b'retrained').hexdigest()[:16]})")
