"""The one worker pool: `fn` over items in spawned processes, results in item order.

    for result in ordered_map(render_one, indices, workers=2, initializer=load, initargs=(config,)):
        ...

With `workers` <= 1 everything runs in this process (the initializer too), so a caller has one
code path; `isolate=True` runs it in one worker process instead. Each spawned worker first limits
its compute threads (OpenMP, torch, Dr.Jit) to `threads` (default: the cores divided among the
workers), then calls `initializer(*initargs)`.

Faults: a worker that dies (a signal, `os._exit`, a crash in native code) is noticed at once and
raises `WorkerDied` naming the item and the last `note()` the worker sent, or, with `retry`,
its item is replaced by `retry(item, died)` and run again in a fresh worker. An exception raised
by `fn` is raised here. Workers ignore SIGINT, so Ctrl-C reaches only this process; closing the
iterator early (a `break` in the caller's loop), an exception or Ctrl-C here terminates every
worker before the iterator is left. A worker whose parent is gone exits after its current item.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import threading
from collections import deque
from multiprocessing.connection import Connection, wait
from typing import Any, Callable, Iterable, Iterator

_channel: Connection | None = None
"""In a worker process: the pipe to the parent (what `note` writes to)."""


class WorkerDied(RuntimeError):
    """A worker process ended while it ran `item` (None: while it started)."""

    def __init__(self, item: Any, exitcode: int | None, note: str | None):
        self.item, self.exitcode, self.note = item, exitcode, note
        where = "while starting" if item is None else f"on {item!r}"
        super().__init__(f"worker process died ({describe_exit(exitcode)}) {where}"
                         + (f" during {note}" if note else ""))


def describe_exit(exitcode: int | None) -> str:
    """'signal 6' for a process killed by a signal, else 'exit code N'."""
    if exitcode is not None and exitcode < 0:
        return f"signal {-exitcode}"
    return f"exit code {exitcode}"


def note(text: str | None) -> None:
    """In a worker: tell the parent what runs now (`WorkerDied.note` if the worker dies); None
    clears it. Does nothing in the parent process."""
    if _channel is not None:
        _channel.send(("note", text))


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


def _serve(conn: Connection, fn: Callable, threads: int, libraries: tuple[str, ...],
           initializer: Callable | None, initargs: tuple) -> None:
    """A worker's life: start, then (key, item) -> ("done", key, fn(item)) until told to stop or
    the parent is gone."""
    global _channel
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _channel = conn
    try:
        limit_threads(threads, libraries)
        if initializer is not None:
            initializer(*initargs)
    except BaseException as err:  # handed to the parent, which raises it
        _send_error(conn, None, err)
        return
    conn.send(("ready",))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if task is None:
            return
        key, item = task
        try:
            result = fn(item)
        except BaseException as err:
            _send_error(conn, key, err)
            continue
        conn.send(("done", key, result))


def _send_error(conn: Connection, key: int | None, err: BaseException) -> None:
    try:
        conn.send(("error", key, err))
    except Exception:  # an exception that does not pickle
        conn.send(("error", key, RuntimeError(f"{type(err).__name__}: {err}")))


class _Worker:
    """One spawned process and its pipe, and the task it runs."""

    def __init__(self, ctx, fn: Callable, start_args: tuple):
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_serve, args=(child, fn, *start_args), daemon=True)
        with _sigint_ignored():  # the child starts with SIGINT ignored: a Ctrl-C while it imports prints nothing
            self.process.start()
        child.close()
        self.ready, self.key, self.item, self.note = False, None, None, None

    def give(self, key: int, item: Any) -> None:
        self.key, self.item, self.note = key, item, None
        self.conn.send((key, item))

    def messages(self) -> list:
        """Everything the worker sent so far (also after it died)."""
        out = []
        try:
            while self.conn.poll():
                out.append(self.conn.recv())
        except (EOFError, OSError):
            pass
        return out

    def stop(self, gently: bool) -> None:
        if gently and self.process.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(10)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


class _sigint_ignored:
    """SIGINT ignored in this process for the block (main thread only; elsewhere nothing changes)."""

    def __enter__(self):
        self.previous = None
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, signal.SIG_IGN)

    def __exit__(self, *exc):
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)


def ordered_map(fn: Callable, items: Iterable, workers: int = 1, initializer: Callable | None = None,
                initargs: tuple = (), threads: int | None = None, libraries: tuple[str, ...] = (),
                retry: Callable[[Any, WorkerDied], Any] | None = None, isolate: bool = False) -> Iterator:
    """Yield `fn(item)` for every item, in order (see the module docstring). `fn` and
    `initializer` must be importable module-level functions when processes are used.

    `retry(item, died)`: the item to run in place of one whose worker died, or None to raise the
    `WorkerDied`; without it a dead worker raises."""
    items = list(items)
    processes = workers if workers > 1 else (1 if isolate else 0)
    if not items:
        return
    if processes == 0:
        if initializer is not None:
            initializer(*initargs)
        yield from map(fn, items)
        return
    ctx = mp.get_context("spawn")
    start_args = (threads or default_threads(processes), libraries, initializer, initargs)
    pool: list[_Worker] = []
    finished = False
    try:
        pool = [_Worker(ctx, fn, start_args) for _ in range(min(processes, len(items)))]
        pending, results, next_key = deque(enumerate(items)), {}, 0
        while next_key < len(items):
            for w in pool:  # before yielding: the workers go on while the caller handles a result
                if w.key is None and pending:
                    w.give(*pending.popleft())
            while next_key in results:
                yield results.pop(next_key)
                next_key += 1
            if next_key >= len(items):
                break
            busy = [w for w in pool if w.key is not None or not w.ready]
            wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for i, w in enumerate(pool):
                for message in w.messages():
                    if message[0] == "note":
                        w.note = message[1]
                    elif message[0] == "ready":
                        w.ready = True
                    elif message[0] == "done":
                        results[message[1]] = message[2]
                        w.key = None
                    else:  # ("error", key, exception)
                        raise message[2]
                if w.process.is_alive() or w.process.exitcode is None:
                    continue
                key = w.key
                if not w.ready or key is not None:  # died starting or on an item (an idle one is only replaced)
                    died = WorkerDied(w.item if w.ready else None, w.process.exitcode, w.note)
                    again = retry(w.item, died) if retry is not None and w.ready else None
                    if again is None:
                        raise died
                    pending.appendleft((key, again))
                w.stop(gently=False)
                pool[i] = _Worker(ctx, fn, start_args)
        finished = True
    finally:
        for w in pool:
            w.stop(gently=finished)
