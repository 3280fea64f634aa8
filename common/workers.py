"""The one worker pool: `fn` over items in spawned processes, results in item order.

    for result in ordered_map(render_one, indices, workers=2, initializer=load, initargs=(config,)):
        ...

With `workers` <= 1 everything runs in this process (the initializer too), so a caller has one
code path. Each spawned worker first limits its compute threads (OpenMP, torch, Dr.Jit) to
`threads` (default: the cores divided among the workers), then calls `initializer(*initargs)`.
Closing the iterator early (a `break` in the caller's loop) terminates the workers.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import sys
from typing import Callable, Iterable, Iterator


def default_threads(workers: int) -> int:
    """Compute threads per worker when `workers` processes share this machine's cores."""
    return max(1, (os.cpu_count() or 1) // max(workers, 1))


def limit_threads(threads: int, libraries: tuple[str, ...] = ()) -> None:
    """Cap OpenMP threads at `threads`, and torch's / Dr.Jit's where named in `libraries` (imported
    for that; loaded ones are always capped)."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    for name in libraries:
        __import__(name)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)
    if "drjit" in sys.modules:
        sys.modules["drjit"].set_thread_count(threads)


def _start(threads: int, libraries: tuple[str, ...], initializer: Callable | None, initargs: tuple) -> None:
    limit_threads(threads, libraries)
    if initializer is not None:
        initializer(*initargs)


def ordered_map(fn: Callable, items: Iterable, workers: int = 1, initializer: Callable | None = None,
                initargs: tuple = (), threads: int | None = None,
                libraries: tuple[str, ...] = ()) -> Iterator:
    """Yield `fn(item)` for every item, in order (see the module docstring). `fn` and
    `initializer` must be importable module-level functions when `workers` > 1."""
    items = list(items)
    if workers <= 1:
        if initializer is not None:
            initializer(*initargs)
        yield from map(fn, items)
        return
    init = (threads or default_threads(workers), libraries, initializer, initargs)
    with mp.get_context("spawn").Pool(workers, initializer=_start, initargs=init) as pool:
        yield from pool.imap(fn, items)
