"""Calling a (possibly hostile) estimator: a time limit, fresh inputs, and a checked result.

Whatever an estimator does — raise, hang, return None, a list of dicts, a generator that raises
midway, NaN poses — the benchmark gets back `Outcome`s: valid estimates by slot and an error text
for every slot without one. Nothing it does reaches the observation that other estimators see.
"""
from __future__ import annotations

import copy
import signal
import threading
import time
from dataclasses import dataclass, field
from numbers import Integral

from perception import Observation, PoseEstimate


class EstimateTimeout(Exception):
    """An estimate call ran past its time limit."""


REARM_S = 0.5
"""After the time limit, the interval at which a call that caught the timeout is interrupted again."""


@dataclass
class Outcome:
    """What one estimate call gave: valid estimates and error texts by slot, and its wall time."""

    valid: dict[int, PoseEstimate] = field(default_factory=dict)
    errors: dict[int, str] = field(default_factory=dict)
    latency_s: float = 0.0
    call_error: str | None = None
    """Why the whole call failed (raised, timed out, returned no list); None when it returned."""


def call_with_timeout(fn, timeout_s: float | None):
    """`fn()`, or EstimateTimeout after `timeout_s` seconds (None: no limit).

    In the main thread a POSIX interval timer interrupts the call (Python code, sleeps) and, should
    the call catch that, again every `REARM_S` seconds until it ends; elsewhere (e.g. a Ray actor's
    thread) the call runs in a daemon thread that is abandoned on timeout. A call that swallows
    every interruption still ends as a timeout in `run_estimator`, which checks the elapsed time.
    """
    if timeout_s is None:
        return fn()
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        armed = [True]

        def _expire(signum, frame):
            if armed[0]:  # not once the call has returned
                raise EstimateTimeout(f"timed out after {timeout_s:g} s")

        previous = signal.signal(signal.SIGALRM, _expire)
        signal.setitimer(signal.ITIMER_REAL, timeout_s, REARM_S)
        try:
            return fn()
        finally:
            armed[0] = False
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    box: dict = {}

    def _target():
        try:
            box["value"] = fn()
        except BaseException as err:  # handed to the caller's thread
            box["error"] = err

    worker = threading.Thread(target=_target, daemon=True)
    worker.start()
    worker.join(timeout_s)
    if worker.is_alive():
        raise EstimateTimeout(f"timed out after {timeout_s:g} s")
    if "error" in box:
        raise box["error"]
    return box["value"]


def _materialise(result) -> list:
    """The estimator's return value as a list; TypeError when it is not a list-like of estimates."""
    if result is None:
        raise TypeError("estimate() returned None; expected a list of PoseEstimate")
    if isinstance(result, (PoseEstimate, dict, str, bytes)) or not hasattr(result, "__iter__"):
        raise TypeError(f"estimate() returned a {type(result).__name__}; expected a list of PoseEstimate")
    return list(result)  # a generator runs (and may raise) here, inside the time limit


def _has_slot(e) -> bool:
    """A PoseEstimate whose slot is an integer (a usable dict key and record field)."""
    return isinstance(e, PoseEstimate) and isinstance(e.slot, Integral) and not isinstance(e.slot, bool)


def run_estimator(estimator, obs: Observation, info: dict, timeout_s: float | None) -> Outcome:
    """Call `estimator` on a private copy of `obs` (and of `info` for ground-truth estimators).

    Raising, timing out (a call that returns after `timeout_s`, whatever it returns) or returning
    something that is not a list of valid PoseEstimates becomes per-slot error texts; the
    best-scored valid estimate of each slot is kept.
    """
    slots = [o["slot"] for o in info["objects"]]
    private = obs.copy()
    uses_truth = bool(getattr(estimator, "uses_ground_truth", False))
    start = time.perf_counter()
    try:
        call = (lambda: _materialise(estimator.estimate(private, ground_truth=copy.deepcopy(info)))) if uses_truth \
            else (lambda: _materialise(estimator.estimate(private)))
        estimates = call_with_timeout(call, timeout_s)
    except Exception as err:  # an estimator's failure is a recorded miss, never a crash of the run
        message = str(err) if isinstance(err, EstimateTimeout) else f"{type(err).__name__}: {err}"
        return Outcome({}, {s: message for s in slots}, time.perf_counter() - start, message)
    latency = time.perf_counter() - start
    if timeout_s is not None and latency > timeout_s:  # it caught the interruption: its output does not count
        message = f"timed out after {timeout_s:g} s"
        return Outcome({}, {s: message for s in slots}, latency, message)
    outcome = Outcome(latency_s=latency)
    strays = sorted({type(e).__name__ if not isinstance(e, PoseEstimate) else f"PoseEstimate with slot {e.slot!r}"
                     for e in estimates if not _has_slot(e)})
    for e in estimates:
        if not _has_slot(e):
            continue
        problems = e.problems()
        if problems:
            outcome.errors[e.slot] = "invalid estimate: " + "; ".join(problems)
        elif e.slot not in outcome.valid or e.score > outcome.valid[e.slot].score:
            outcome.valid[e.slot] = e
    failures = getattr(estimator, "last_failures", None)
    failures = failures if isinstance(failures, dict) else {}
    for slot in slots:
        if slot not in outcome.valid and slot not in outcome.errors:
            outcome.errors[slot] = f"returned {', '.join(strays)} items, not PoseEstimate" if strays \
                else str(failures.get(slot, "no estimate"))
    return outcome
