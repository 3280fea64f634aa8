"""One run per output directory: an exclusive `flock` on OUT/.lock, which holds the owner's pid.

The operating system drops the lock when its process ends, however it ends (even `kill -9`), so
a lock file left by a dead run is simply taken over; a second live run is refused at once.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

LOCK_FILE = ".lock"


class OutInUse(ValueError):
    """Another live process holds the output directory."""


class OutLock:
    """Holds OUT/.lock from construction until `release` (or this process's end).

    Raises `OutInUse` ("OUT is in use by another run (pid N)") when another process holds it, and
    OSError when OUT cannot be created."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self._file = open(self.out / LOCK_FILE, "a+", encoding="utf-8")
        try:
            fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._file.seek(0)
            owner = self._file.read().strip() or "unknown"
            self._file.close()
            raise OutInUse(f"{self.out} is in use by another run (pid {owner})") from None
        self._file.seek(0)
        self._file.truncate()
        self._file.write(f"{os.getpid()}\n")
        self._file.flush()

    def release(self) -> None:
        """Let another run use OUT (the lock file stays; its pid no longer holds anything)."""
        if not self._file.closed:
            self._file.close()
