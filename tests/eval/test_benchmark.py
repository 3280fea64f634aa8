import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from eval.bench.config import BenchmarkConfig
from eval.benchmark import main, run
from eval.records import read_records
from tests.eval.conftest import CLI_SMALL, SMALL, records_content

ROOT = Path(__file__).resolve().parents[2]
def test_failing_estimators_become_recorded_misses(tmp_path):
    config = BenchmarkConfig(estimators=("oracle", "tests.eval.failing_estimators:RaisingEstimator",
                                         "tests.eval.failing_estimators:NaNEstimator"), **SMALL)
    records = read_records(run(config, tmp_path, progress=False))
    by = {e: [r for r in records if r["estimator"] == e] for e in ("oracle", "raising", "nan_pose")}
    assert by["oracle"] and all(r["pred"] is not None for r in by["oracle"])
    assert all(r["pred"] is None and "always fails" in r["error"] for r in by["raising"])
    assert all(r["pred"] is None and "not finite" in r["error"] for r in by["nan_pose"])
    assert all(r["grasp"] == {"success": False, "reason": "no_estimate"} for r in by["raising"])
    assert len(by["raising"]) == len(by["oracle"]) == len(by["nan_pose"])
    assert (tmp_path / "qualitative").is_dir()


def test_unknown_estimator_is_a_clear_error(tmp_path, capsys):
    assert main(["--estimators", "no_such_estimator", "--out", str(tmp_path)]) == 2
    assert "unknown estimator 'no_such_estimator'" in capsys.readouterr().err


def test_workers_one_and_two_write_identical_records(tmp_path):
    """Also for a network (keypose): estimates run at the same torch thread count in every layout."""
    config = BenchmarkConfig(estimators=("oracle", "keypose"), **{**SMALL, "image_size": (160, 120)})
    one = read_records(run(config, tmp_path / "one", workers=1, progress=False))
    two = read_records(run(config, tmp_path / "two", workers=2, progress=False))
    assert records_content(one) == records_content(two) and len(one) > 0
    assert any(r["pred"] is not None for r in one if r["estimator"] == "keypose")


@pytest.mark.slow  # end to end: kill -9 of a benchmark process, then its resume
def test_a_killed_run_resumes_without_loss_or_duplication(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "eval.benchmark", "--estimators", "oracle", "--out", str(out), "--no-grasp",
           *CLI_SMALL, "--scenes", "4"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    done = out / "done.txt"
    deadline = time.time() + 600
    while time.time() < deadline and not (done.exists() and len(done.read_text().split()) >= 1):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(done.read_text().split())
    assert 1 <= finished < 4
    with open(out / "records.jsonl", "a") as f:  # a scene cut short mid-line
        f.write('{"scene": "test-00003", "estimator": "oracle", "cat')
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    resumed = read_records(out / "records.jsonl")  # raises on duplicates or broken lines
    assert sorted({r["scene"] for r in resumed}) == [f"test-0000{i}" for i in range(4)]
    fresh = read_records(run(BenchmarkConfig(estimators=("oracle",), grasp=False, **{**SMALL, "scenes": 4}),
                             tmp_path / "fresh", progress=False))
    assert records_content(resumed) == records_content(fresh)
    assert json.loads((out / "metrics.json").read_text())["splits"]["all"]["oracle"]["n_gt"] == len(fresh)


@pytest.fixture(scope="module")
def example_plugin():
    plugin = ROOT / "examples" / "tgrasp_plugin_example"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "--no-deps", "--no-build-isolation", "-e", str(plugin)], check=True)
    yield "centroid_depth"
    subprocess.run([*pip, "uninstall", "-y", "tgrasp-plugin-example"], check=True)


@pytest.mark.slow  # end to end: pip installs the example plug-in
def test_the_example_plugin_runs_by_name(example_plugin, tmp_path):
    result = subprocess.run([sys.executable, "-m", "eval.benchmark", "--estimators", example_plugin, "oracle",
                             "--out", str(tmp_path), *CLI_SMALL, "--scenes", "2"], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    records = read_records(tmp_path / "records.jsonl")
    assert {r["estimator"] for r in records} == {"centroid_depth", "oracle"}
    assert any(r["pred"] is not None for r in records if r["estimator"] == "centroid_depth")


def test_ray_without_ray_installed_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else find_spec(name, *a))
    assert main(["--estimators", "oracle", "--ray", "--out", str(tmp_path / "run"), *CLI_SMALL]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --ray needs Ray") and "Traceback" not in err
    assert not (tmp_path / "run" / "config.json").exists()


@pytest.mark.slow  # a local Ray instance and two 2-scene runs: about a minute on 2 cores
def test_ray_backend_matches_two_local_workers(tmp_path):
    ray = pytest.importorskip("ray", reason="the ray extra, which make test-all installs")
    config = BenchmarkConfig(estimators=("oracle", "oracle_5mm_5deg"), **{**SMALL, "scenes": 2})
    local = read_records(run(config, tmp_path / "local", workers=2, progress=False))
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        remote = read_records(run(config, tmp_path / "ray", workers=2, use_ray=True, progress=False))
    finally:
        ray.shutdown()
    assert len({r["scene"] for r in local}) == 2 and any(r["grasp"] is not None for r in local)
    assert records_content(local) == records_content(remote)
