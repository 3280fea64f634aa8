"""scripts/gpu_run.sh: the toy run through every stage, the no-CUDA refusal, and the budget logic."""
from __future__ import annotations

import json
import os
import subprocess
import zipfile
import sys
import time
from pathlib import Path

import pytest

from scripts.gpu_run.budget import STAGES, BudgetConfig, planned_steps, stage_deadlines, toy_budget
from scripts.gpu_run.device import cuda_device_problem
from scripts.gpu_run.install import SetupError, ensure_environment, pinned_requirements
from scripts.gpu_run.report import TIMING_KEYS, finish_manifest
from scripts.gpu_run.runner import run_stage

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "scripts" / "gpu_run.sh"


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """One toy run (CPU, tiny sizes): (exit code, OUT_DIR, printed output)."""
    root = tmp_path_factory.mktemp("gpu_run")
    out = root / "out"
    run = subprocess.run([str(SCRIPT), str(out), "--toy", "--work", str(root / "work")], capture_output=True,
                         text=True, timeout=900, env={**os.environ, "PYTHON": sys.executable})
    return run.returncode, out, run.stdout + run.stderr


@pytest.mark.slow  # end to end: the GPU command's toy pipeline (about a minute)
def test_toy_run_passes_every_stage(toy):
    code, out, printed = toy
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0 and summary["ok"], printed[-3000:]
    assert list(summary["stages"]) == ["setup", *STAGES]
    assert all(s["status"] == "ok" for s in summary["stages"].values())
    assert summary["mode"] == "toy" and summary["outputs"]["checkpoint/model.pt"] > 0


@pytest.mark.slow  # end to end: the GPU command's toy pipeline (about a minute)
def test_toy_run_writes_a_loadable_checkpoint_and_its_record(toy):
    from perception.stereopose.checkpoint import load_model

    _, out, _ = toy
    assert load_model(out / "checkpoint").config.name == "cpu"
    assert (out / "checkpoint" / "model.pt").stat().st_size <= 25e6
    record = json.loads((out / "train.json").read_text())
    assert record["steps"] == 3 and record["stop_reason"] == "steps" and record["data"]["samples"] > 0
    assert set(record["final_losses"]) >= {"total", "nocs", "chamfer"}
    for png in (out / "loss_curve.png", out / "checkpoint" / "loss_curve.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # end to end: the GPU command's toy pipeline (about a minute)
def test_toy_run_reports_the_timings_and_evaluations(toy):
    _, out, _ = toy
    timings = json.loads((out / "timings.json").read_text())
    for key in TIMING_KEYS:
        assert isinstance(timings[key], float) and timings[key] > 0, key
    assert timings["render_backend"] in ("llvm", "scalar") and timings["train_batch_size"] == 4
    assert timings["datagen"]["train_data"]["scenes"] == 3 and timings["datagen"]["train_data"]["samples"] > 0
    nocs = json.loads((out / "eval" / "nocs_eval.json").read_text())
    assert nocs["exported"]["samples"] > 0 and nocs["export_changes_front_l1_by"] == 0.0  # fp32 export: no change
    pose = json.loads((out / "eval" / "pose" / "summary.json").read_text())
    assert pose["splits"]["bottle"]["stereopose"]["n_gt"] >= 1


@pytest.mark.skipif(cuda_device_problem() is None, reason="this machine has a GPU")
def test_full_run_without_cuda_says_so_and_stops_at_once(tmp_path):
    start = time.monotonic()
    run = subprocess.run([str(SCRIPT), str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "error: no CUDA device" in run.stderr
    assert "Traceback" not in run.stderr + run.stdout
    assert time.monotonic() - start < 60
    assert not (tmp_path / "out").exists()  # nothing was started


def test_bad_minutes_name_the_allowed_range(tmp_path):
    run = subprocess.run([str(SCRIPT), str(tmp_path / "out"), "--toy", "--minutes", "0.5"], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 2 and "--minutes must be in [3, 240], got 0.5" in run.stderr


def test_deadlines_are_ordered_and_end_with_the_budget():
    budget = BudgetConfig(minutes=12)
    deadlines = stage_deadlines(budget, setup_end_s=30)
    values = [deadlines[name] for name in STAGES]
    assert values == sorted(values) and values[0] > 30
    assert values[-1] == pytest.approx(budget.total_s - budget.finish_s)
    data = deadlines["train_data"] - deadlines["test_data"]
    training = deadlines["train"] - deadlines["train_data"]
    assert data == pytest.approx(budget.train_data_share / (1 - budget.train_data_share) * training)


def test_a_short_run_shrinks_the_fixed_stages_and_keeps_time_to_train():
    budget = BudgetConfig(minutes=4)
    deadlines = stage_deadlines(budget, setup_end_s=60)
    left = budget.total_s - budget.finish_s - 60
    fixed = left - (deadlines["train"] - deadlines["test_data"])
    assert fixed == pytest.approx(budget.fixed_share_max * left)
    with pytest.raises(ValueError, match="no time left"):
        stage_deadlines(budget, setup_end_s=budget.total_s)
    assert toy_budget().fixed_s["collision"] == 60.0


def test_planned_steps_fit_the_seconds():
    assert planned_steps(100.0, 0.1, safety=0.8) == 800
    assert planned_steps(100.0, 0.1, max_steps=3) == 3 and planned_steps(0.0, 0.1) == 1
    with pytest.raises(ValueError, match="step time"):
        planned_steps(10.0, 0.0)


@pytest.mark.slow  # end to end: a stage process killed at its deadline
def test_a_stage_past_its_deadline_is_stopped_with_its_children(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    child = ("import subprocess, sys, time; "
             "g = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)']); "
             f"open({str(pid_file)!r}, 'w').write(str(g.pid)); time.sleep(120)")
    result = run_stage("sleepy", [sys.executable, "-c", child], time.time() + 3.0, tmp_path / "log.txt", grace_s=1.0)
    assert result.status == "deadline" and result.seconds < 60
    grandchild = int(pid_file.read_text())
    time.sleep(0.5)
    assert not _running(grandchild)  # killed with its group, not orphaned
    failed = run_stage("bad", [sys.executable, "-c", "raise SystemExit('broken on purpose')"], time.time() + 60,
                       tmp_path / "log2.txt")
    assert failed.status == "failed" and failed.returncode == 1 and "broken on purpose" in failed.note


def _running(pid: int) -> bool:
    """True while `pid` exists and is not a zombie (Linux /proc)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def test_no_gpu_is_reported_from_the_probes():
    assert cuda_device_problem(nodes=[], smi=None) == "no /dev/nvidia* device and no nvidia-smi on PATH"
    assert cuda_device_problem(nodes=["/dev/nvidia0"], smi=[]) == "nvidia-smi lists no GPU"
    assert cuda_device_problem(nodes=[], smi=["GPU 0: NVIDIA H100 80GB HBM3"]) is None
    assert cuda_device_problem(nodes=["/dev/nvidia0"], smi=None) is None  # torch decides after set-up


def test_a_stopped_shard_directory_is_described_by_what_it_holds(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"scenes": 1000000, "shards": [
        {"file": "shard-00000.npz", "samples": 7, "scenes": [0, 2]},
        {"file": "shard-00001.npz", "samples": 5, "scenes": [2, 4]}]}))
    assert finish_manifest(tmp_path) == {"scenes": 4, "shards": 2, "samples": 12}
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["scenes"] == 4 and manifest["requested_scenes"] == 1000000 and manifest["stopped_at_deadline"]
    assert finish_manifest(tmp_path / "missing") is None


def test_set_up_reads_the_pins_and_names_what_it_cannot_install(tmp_path):
    pins = pinned_requirements(REPO / "pyproject.toml")
    assert pins["torch"] == "2.13.0" and "mitsuba" in pins
    (tmp_path / "pyproject.toml").write_text('[project]\ndependencies = ["numpy", "no-such-package-tgrasp==1.0"]\n')
    with pytest.raises(SetupError, match="not pinned"):
        ensure_environment(tmp_path, tmp_path / "site", time.time() + 60, python=sys.executable)
    (tmp_path / "pyproject.toml").write_text('[project]\ndependencies = ["no-such-package-tgrasp==1.0"]\n')
    (tmp_path / "wheels").mkdir()
    with pytest.raises(SetupError, match="no-such-package-tgrasp==1.0 from the wheels in"):
        ensure_environment(tmp_path, tmp_path / "site", time.time() + 120, python=sys.executable,
                           wheels=tmp_path / "wheels")


def _wheel(folder: Path, name: str, requires: tuple[str, ...] = ()) -> None:
    """A minimal pure-Python wheel NAME-1.0 whose module NAME holds VALUE = 1."""
    dist = f"{name}-1.0.dist-info"
    meta = ("Metadata-Version: 2.1\nName: " + name + "\nVersion: 1.0\n"
            + "".join(f"Requires-Dist: {r}\n" for r in requires))
    files = {f"{name}/__init__.py": "VALUE = 1\n", f"{dist}/METADATA": meta,
             f"{dist}/WHEEL": "Wheel-Version: 1.0\nGenerator: test\nRoot-Is-Purelib: true\nTag: py3-none-any\n"}
    files[f"{dist}/RECORD"] = "".join(f"{f},,\n" for f in files) + f"{dist}/RECORD,,\n"
    with zipfile.ZipFile(folder / f"{name}-1.0-py3-none-any.whl", "w") as z:
        for path, text in files.items():
            z.writestr(path, text)


@pytest.mark.slow  # end to end: pip installs into a scratch venv
def test_set_up_installs_only_what_is_missing_with_its_requirements(tmp_path):
    import numpy

    (tmp_path / "wheels").mkdir()
    _wheel(tmp_path / "wheels", "tgrasp_fake_dep", requires=("tgrasp_fake_sub", "numpy"))
    _wheel(tmp_path / "wheels", "tgrasp_fake_sub")
    (tmp_path / "pyproject.toml").write_text(
        f'[project]\ndependencies = ["numpy=={numpy.__version__}", "tgrasp_fake_dep==1.0"]\n')
    site = tmp_path / "site"
    env = ensure_environment(tmp_path, site, time.time() + 300, python=sys.executable, wheels=tmp_path / "wheels")
    assert env.installed == ["tgrasp_fake_dep==1.0", "tgrasp_fake_sub"]  # numpy is there already
    assert sorted(p.name for p in site.iterdir() if not p.name.endswith("dist-info")) == ["tgrasp_fake_dep",
                                                                                           "tgrasp_fake_sub"]
    check = subprocess.run([env.python, "-c", "import tgrasp_fake_dep, tgrasp_fake_sub, numpy; print(numpy.__file__)"],
                           env=env.env, capture_output=True, text=True)
    assert check.returncode == 0 and str(site) not in check.stdout
    again = ensure_environment(tmp_path, site, time.time() + 300, python=sys.executable, wheels=tmp_path / "wheels")
    assert again.installed == [] and again.torch["torch"]


@pytest.mark.slow  # ~30 s: two tiny scenes rendered before the stop
def test_training_shards_stopped_mid_run_keep_their_finished_shards(tmp_path):
    import dataclasses
    import signal

    from perception.stereopose.shards import read_manifest
    from scripts.gpu_run.plan import toy_plan

    plan = dataclasses.replace(toy_plan(str(tmp_path / "out"), str(tmp_path / "work")), train_scenes=None,
                               scenes_per_shard=1)
    (tmp_path / "plan.json").write_text(plan.to_json())
    argv = [sys.executable, "-m", "scripts.gpu_run.stage", "train_data", "--plan", str(tmp_path / "plan.json"),
            "--deadline", str(time.time() + 600)]
    child = subprocess.Popen(argv, cwd=REPO, start_new_session=True, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(REPO)})
    manifest = Path(plan.work) / "train_data" / "manifest.json"
    try:
        while child.poll() is None and not (manifest.is_file()
                                            and len(json.loads(manifest.read_text())["shards"]) >= 2):
            time.sleep(0.2)
    finally:
        os.killpg(child.pid, signal.SIGKILL)  # as the orchestrator does at the deadline
        child.wait()
    counts = finish_manifest(manifest.parent)
    kept = read_manifest(manifest.parent)  # every listed shard exists and the format holds
    assert counts["shards"] >= 2 and counts["scenes"] == counts["shards"] and kept.samples == counts["samples"]
    assert json.loads(manifest.read_text())["requested_scenes"] == 1_000_000
