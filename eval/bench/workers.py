"""Where benchmark scenes run: in this process, in local worker processes, or as Ray tasks.

Every backend yields `SceneResult`s in scene order, so the records file is the same whatever the
number of workers (apart from latencies).
"""
from __future__ import annotations

from typing import Iterator

from common.workers import ordered_map
from eval.bench.config import BenchmarkConfig
from eval.bench.scene import SceneResult, SceneRunner

_runner: SceneRunner | None = None


def _init(config: BenchmarkConfig) -> None:
    global _runner
    _runner = SceneRunner(config)


def _run(index: int) -> SceneResult:
    return _runner.run(index)


def run_local(config: BenchmarkConfig, indices: list[int], workers: int) -> Iterator[SceneResult]:
    """Scenes in this process (workers <= 1) or in `workers` spawned processes (`common.workers`)."""
    if not indices:
        return
    if workers <= 1:
        runner = SceneRunner(config)
        try:
            for i in indices:
                yield runner.run(i)
        finally:
            runner.close()
        return
    yield from ordered_map(_run, indices, workers, initializer=_init, initargs=(config,),
                           libraries=("drjit", "torch"))


def run_ray(config: BenchmarkConfig, indices: list[int], address: str | None, workers: int) -> Iterator[SceneResult]:
    """Scenes as tasks on `workers` Ray actors (a local Ray instance when `address` is None)."""
    try:
        import ray
    except ImportError as err:
        raise RuntimeError("--ray needs Ray: pip install 'transparent-grasp[ray]'") from err
    if not ray.is_initialized():
        ray.init(address=address, ignore_reinit_error=True, include_dashboard=False,
                 runtime_env={"working_dir": None} if address is None else None)

    @ray.remote
    class Worker:
        def __init__(self, cfg):
            self.runner = SceneRunner(cfg)

        def run(self, index):
            return self.runner.run(index)

    actors = [Worker.remote(config) for _ in range(max(1, workers))]
    window = 2 * len(actors)  # scenes in flight: enough to keep every actor busy, few to waste on a stop
    pending: dict[int, object] = {}
    for k, i in enumerate(indices):
        pending[i] = actors[k % len(actors)].run.remote(i)
        if len(pending) >= window:
            yield ray.get(pending.pop(next(iter(pending))))  # in scene order
    while pending:
        yield ray.get(pending.pop(next(iter(pending))))
