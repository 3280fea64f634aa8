"""The one resumable shard writer: items (scenes, frames) rendered in parallel into numbered
`.npz` shards plus a manifest.json.

    job = ShardJob(out, items=2000, per_shard=50, make_worker=partial(SceneWorker, cfg, backend), records=SceneWorker.scene,
                   write_shard=write_fn, header={"format": ..., ...})
    manifest = write_shards(job, workers=2)

Item i is what `records(worker, i)` returns (a list of records, deterministic in i); shard k holds the
records of items [k * per_shard, (k + 1) * per_shard) in item order. Shards and manifest are
written atomically, so an interrupted run resumes where it stopped (finished shards are skipped)
and gives the same data; the manifest lists every finished shard after each one.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
from tqdm import tqdm

from common.atomic import atomic_write, atomic_write_text
from common.workers import ordered_map

MANIFEST_FILE = "manifest.json"


class ShardWorker(Protocol):
    """One per process (a renderer, a physics world); close() frees what it holds."""

    def close(self) -> None: ...


@dataclass
class ShardJob:
    """What to write where."""

    out: Path
    """Shard directory (created)."""
    items: int
    """Number of items (>= 1)."""
    per_shard: int
    """Items per shard (>= 1)."""
    make_worker: Callable[[], ShardWorker]
    """Builds a process's worker (picklable: a class or a partial of one)."""
    records: Callable[[ShardWorker, int], list[dict]]
    """(worker, index) -> the records of item `index` (picklable, e.g. a method of the worker's class)."""
    write_shard: Callable[[Path, list[dict]], int]
    """(path, records in item order, maybe none) -> record count; should use `write_npz`."""
    header: dict = field(default_factory=dict)
    """The manifest's fields before "scenes" and "shards" (format, generator settings, ...)."""
    desc: str = "shards"
    """Progress-bar label."""
    unit: str = "item"


def shard_name(k: int) -> str:
    return f"shard-{k:05d}.npz"


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """np.savez_compressed to `path`, atomically."""
    def save(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
    atomic_write(path, save)


def write_manifest(job: ShardJob, counts: dict[int, int]) -> dict:
    """Write manifest.json atomically: the header, "scenes" (the item count) and the finished shards."""
    per, n = job.per_shard, job.items
    manifest = {**job.header, "scenes": n,
                "shards": [{"file": shard_name(k), "samples": counts[k], "scenes": [k * per, min((k + 1) * per, n)]}
                           for k in sorted(counts)]}
    atomic_write_text(job.out / MANIFEST_FILE, json.dumps(manifest, indent=1))
    return manifest


_worker: tuple[ShardWorker, Callable[[ShardWorker, int], list[dict]]] | None = None
"""This process's worker and its records function."""


def _init(job: ShardJob) -> None:
    """Per process: the job's worker."""
    global _worker
    _worker = (job.make_worker(), job.records)


def _run(index: int) -> tuple[int, list[dict]]:
    worker, records = _worker
    return index, records(worker, index)


def _finished_shards(job: ShardJob) -> tuple[dict[int, int], list[int]]:
    """(record counts of the shards already on disk, items still to do)."""
    counts, todo = {}, []
    for k in range((job.items + job.per_shard - 1) // job.per_shard):
        path = job.out / shard_name(k)
        if path.exists():
            with np.load(path) as z:
                counts[k] = int(z["scene"].shape[0])
        else:
            todo += list(range(k * job.per_shard, min((k + 1) * job.per_shard, job.items)))
    return counts, todo


def write_shards(job: ShardJob, workers: int = 1, progress: bool = True) -> dict:
    """Render the missing items of `job` with `workers` processes (1: in this process) and write each
    shard once all its items are in; returns the manifest plus "seconds" (this run's wall time)."""
    if job.items < 1 or job.per_shard < 1:
        raise ValueError(f"--scenes and the scenes per shard must be >= 1, got {job.items} and {job.per_shard}")
    job.out.mkdir(parents=True, exist_ok=True)
    counts, todo = _finished_shards(job)
    pending: dict[int, dict[int, list[dict]]] = {}
    start = time.perf_counter()
    bar = tqdm(total=len(todo), desc=job.desc, unit=job.unit, disable=not progress)
    for index, records in ordered_map(_run, todo, workers, initializer=_init, initargs=(job,),
                                      libraries=("drjit",)):
        k = index // job.per_shard
        pending.setdefault(k, {})[index] = records
        bar.update(1)
        bar.set_postfix(records=sum(counts.values()) + sum(len(r) for p in pending.values() for r in p.values()))
        if len(pending[k]) == min((k + 1) * job.per_shard, job.items) - k * job.per_shard:
            done = pending.pop(k)
            counts[k] = job.write_shard(job.out / shard_name(k), [r for i in sorted(done) for r in done[i]])
            write_manifest(job, counts)
    bar.close()
    manifest = write_manifest(job, counts)
    manifest["seconds"] = time.perf_counter() - start
    return manifest
