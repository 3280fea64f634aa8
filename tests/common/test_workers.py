"""The one worker pool: item order, a dead worker noticed at once (raised or retried), no
worker left behind."""
import multiprocessing as mp
import os
import time

import pytest

from common.workers import WorkerDied, note, ordered_map


def square_or_crash(item):
    """item = (value, crash): squares value, or aborts the worker (SIGABRT) after a note."""
    value, crash = item
    note(f"value {value}")
    if crash:
        os.abort()
    note(None)
    return value * value


def fails(value):
    if value == 2:
        raise ValueError("two is refused")
    return value


def slow(value):
    time.sleep(0.2)
    return value


def test_results_come_in_item_order_and_exceptions_are_raised_here():
    assert list(ordered_map(slow, [3, 1, 2, 0], workers=2)) == [3, 1, 2, 0]
    assert list(ordered_map(slow, [3, 1], workers=1, isolate=True)) == [3, 1]
    with pytest.raises(ValueError, match="two is refused"):
        list(ordered_map(fails, [1, 2, 3], workers=2))
    assert not mp.active_children()


def test_a_dead_worker_is_raised_with_its_item_signal_and_note():
    items = [(1, False), (2, True), (3, False)]
    with pytest.raises(WorkerDied) as caught:
        list(ordered_map(square_or_crash, items, workers=2))
    assert caught.value.item == (2, True) and caught.value.exitcode == -6 and caught.value.note == "value 2"
    assert "signal 6" in str(caught.value)
    assert not mp.active_children()


def test_retry_runs_a_replacement_item_in_a_fresh_worker():
    seen = []

    def retry(item, died):
        seen.append((item, died.exitcode))
        return (item[0] + 10, False)
    items = [(1, False), (2, True), (3, False), (4, True)]
    for workers in (1, 2):
        seen.clear()
        assert list(ordered_map(square_or_crash, items, workers, retry=retry, isolate=True)) == [1, 144, 9, 196]
        assert sorted(seen) == [((2, True), -6), ((4, True), -6)]
    assert not mp.active_children()


def test_leaving_early_stops_every_worker():
    for value in ordered_map(slow, range(20), workers=2):
        if value == 1:
            break
    assert not mp.active_children()
