"""Faults around a benchmark run: an estimator that kills its process, two runs on one --out, Ctrl-C.
Each ends in a recorded miss or a one-line message, with no hang, no duplicated or lost record."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from eval.bench.config import BenchmarkConfig
from eval.bench.lock import LOCK_FILE, OutInUse, OutLock
from eval.benchmark import main, run
from eval.records import read_records
from tests.eval.conftest import CLI_SMALL, SMALL, records_content

ROOT = Path(__file__).resolve().parents[2]
HOSTILE = "tests.eval.failing_estimators:"


def _command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "eval.benchmark", "--estimators", "oracle", "--out", str(out), "--no-grasp",
            *CLI_SMALL, *extra]


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _wait_for(predicate, seconds: float = 300) -> None:
    deadline = time.time() + seconds
    while not predicate():
        assert time.time() < deadline, "timed out waiting"
        time.sleep(0.1)


@pytest.mark.slow  # 45-60 s on 2 busy cores: each crash starts a fresh worker
@pytest.mark.parametrize("workers, crasher, signal_number", [(2, "Aborter", 6), (1, "Segfaulter", 11)])
def test_an_estimator_that_kills_its_process_is_a_recorded_miss(tmp_path, workers, crasher, signal_number):
    """With one worker as with two: the crash is the crasher's miss on every scene, the other
    estimator's records are those of a run without it, and the run ends."""
    config = BenchmarkConfig(estimators=("oracle", HOSTILE + crasher), grasp=False, **{**SMALL, "scenes": 2})
    records = read_records(run(config, tmp_path / "crash", workers=workers, progress=False))
    crashed = [r for r in records if r["estimator"] != "oracle"]
    oracle = [r for r in records if r["estimator"] == "oracle"]
    assert crashed and len(crashed) == len(oracle)
    assert all(r["pred"] is None and r["error"] == f"process crashed (signal {signal_number})" for r in crashed)
    alone = BenchmarkConfig(estimators=("oracle",), grasp=False, **{**SMALL, "scenes": 2})
    assert records_content(oracle) == records_content(read_records(run(alone, tmp_path / "alone", progress=False)))


@pytest.mark.slow  # ~27 s on 2 busy cores: a five-scene command-line run
def test_a_second_run_on_one_out_is_refused_at_once_and_the_first_is_intact(tmp_path, capsys):
    out = tmp_path / "run"
    first = subprocess.Popen(_command(out, "--scenes", "5"), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _wait_for(lambda: (out / LOCK_FILE).is_file() and (out / LOCK_FILE).read_text().strip() == str(first.pid))
    start = time.perf_counter()
    assert main(_command(out, "--scenes", "5")[3:]) == 2
    refused_after = time.perf_counter() - start
    err = capsys.readouterr().err
    assert err == f"error: {out} is in use by another run (pid {first.pid})\n"
    assert refused_after < 30  # no scene was run
    assert first.wait(600) == 0, first.stderr.read()
    records = read_records(out / "records.jsonl")  # raises on a second record of one object
    scenes = [f"test-0000{i}" for i in range(5)]
    assert sorted({r["scene"] for r in records}) == scenes and (out / "done.txt").read_text().split() == scenes


def test_a_lock_left_by_a_dead_run_is_taken_over(tmp_path):
    out = tmp_path / "run"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    out.mkdir()
    (out / LOCK_FILE).write_text(dead.stdout)  # its pid, no longer holding anything
    lock = OutLock(out)
    assert (out / LOCK_FILE).read_text() == f"{os.getpid()}\n"
    holder = subprocess.run([sys.executable, "-c", "import sys; from eval.bench.lock import OutLock\n"
                             "try:\n    OutLock(sys.argv[1])\nexcept Exception as err:\n    print(err)", str(out)],
                            cwd=ROOT, capture_output=True, text=True)
    assert holder.stdout.strip() == f"{out} is in use by another run (pid {os.getpid()})"
    lock.release()
    OutLock(out).release()
    with pytest.raises(OutInUse):  # one process, two runs: refused as well
        held = OutLock(out)
        OutLock(out)
    held.release()


@pytest.mark.slow  # ~30-80 s on 2 busy cores: a run, its interruption and its resumption
def test_ctrl_c_with_two_workers_is_one_line_and_exit_130_and_the_rerun_resumes(tmp_path):
    out = tmp_path / "run"
    cmd = _command(out, "--workers", "2", "--scenes", "5")
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    _wait_for(lambda: (out / "done.txt").is_file() and len((out / "done.txt").read_text().split()) >= 1)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends to the whole foreground group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    done = len((out / "done.txt").read_text().split())
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip()]
    assert lines[-1] == f"interrupted: {done} scenes done, rerun the same command to resume"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    _wait_for(lambda: not _group_alive(proc.pid), 15)  # no worker outlived the run (a zombie is reaped soon)
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    records = read_records(out / "records.jsonl")
    assert sorted({r["scene"] for r in records}) == [f"test-0000{i}" for i in range(5)]


@pytest.mark.slow  # ~65 s on 2 busy cores: a local Ray instance
def test_a_ray_worker_that_dies_is_a_one_line_error_naming_the_scene(tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    cmd = [*_command(out, "--scenes", "1", "--ray", "--workers", "1")]
    cmd[cmd.index("--estimators") + 1:cmd.index("--estimators") + 2] = ["oracle", HOSTILE + "Aborter"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 2
    assert "error: a Ray worker died on scene test-00000 (" in done.stderr and "Traceback" not in done.stderr
