"""Child processes that do not outlive the command that started them.

    children = Children()
    with children.stopped_on_exit():                       # SIGTERM becomes SystemExit here
        code = children.run(cmd, stdout=log)              # from any thread; returns the exit code

When the block is left by an exception (Ctrl-C, `kill PID`, an error), every child still running
is sent SIGTERM, then SIGKILL after `grace` seconds, and `run` refuses new children, so queued
work does not start after the command was stopped.
"""
from __future__ import annotations

import signal
import subprocess
import threading
from contextlib import contextmanager
from typing import Iterator


class Children:
    """A set of running child processes, stopped together."""

    def __init__(self, grace: float = 10.0):
        self.grace = grace
        self._running: set[subprocess.Popen] = set()
        self._lock = threading.Lock()
        self._stopping = False

    def run(self, cmd: list[str], **popen_kwargs) -> int:
        """Run `cmd` to its end and return its exit code; RuntimeError once the set is stopping."""
        with self._lock:
            if self._stopping:
                raise RuntimeError(f"not started (the command is stopping): {' '.join(cmd[:4])} ...")
            process = subprocess.Popen(cmd, **popen_kwargs)
            self._running.add(process)
        try:
            return process.wait()
        finally:
            with self._lock:
                self._running.discard(process)

    def stop(self) -> None:
        """SIGTERM every running child, SIGKILL those still alive after `grace` seconds."""
        with self._lock:
            self._stopping = True
            running = list(self._running)
        for process in running:
            process.terminate()
        for process in running:
            try:
                process.wait(self.grace)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()

    @contextmanager
    def stopped_on_exit(self) -> Iterator["Children"]:
        """Stop the children if the block raises; in the main thread, SIGTERM raises SystemExit(143)."""
        previous = None
        if threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGTERM, _terminate)
        try:
            yield self
        except BaseException:
            self.stop()
            raise
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)


def _terminate(signum, frame) -> None:
    raise SystemExit(128 + signum)
