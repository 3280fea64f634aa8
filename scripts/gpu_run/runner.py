"""Run one stage as a child process with a hard deadline (standard library only).

The child gets its own process session, so at the deadline the whole group (its pool workers,
DataLoader workers) can be stopped: first SIGTERM to the child alone (a training stage turns it
into a checkpoint), then, after `grace_s`, SIGKILL to the group. Output goes to a log file.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path


@dataclass
class StageResult:
    """How a stage ended. status: "ok", "failed" (non-zero exit), "deadline" (stopped at its
    deadline), "skipped" (a prerequisite is missing)."""

    name: str
    status: str
    seconds: float
    returncode: int | None = None
    note: str = ""
    log: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def log_tail(path: Path, lines: int = 6) -> str:
    """The last non-empty lines of a log file ('' when absent), for error notes."""
    if not path.is_file():
        return ""
    text = path.read_text(errors="replace").replace("\r", "\n")
    return "\n".join([line for line in text.splitlines() if line.strip()][-lines:])


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def run_stage(name: str, argv: list[str], deadline: float, log: Path, env: dict[str, str] | None = None,
              cwd: str | Path | None = None, grace_s: float = 15.0) -> StageResult:
    """Run `argv` until it exits or until `deadline` (time.time() seconds), logging to `log`."""
    log.parent.mkdir(parents=True, exist_ok=True)
    start = time.time()
    with open(log, "ab") as sink:
        child = subprocess.Popen(argv, stdout=sink, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 env=env, cwd=cwd, start_new_session=True)
        stopped = False
        try:
            child.wait(timeout=max(deadline - time.time(), 0.0))
        except subprocess.TimeoutExpired:
            stopped = True
            child.send_signal(signal.SIGTERM)
            try:
                child.wait(timeout=grace_s)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()
        finally:
            _signal_group(child.pid, signal.SIGKILL)  # leftovers of the group (pool workers)
    seconds = time.time() - start
    if stopped:
        return StageResult(name, "deadline", seconds, child.returncode, "stopped at its deadline", str(log))
    if child.returncode != 0:
        return StageResult(name, "failed", seconds, child.returncode, log_tail(log), str(log))
    return StageResult(name, "ok", seconds, 0, "", str(log))
