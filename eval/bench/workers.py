"""Where benchmark scenes run: in this process, in local worker processes, or as Ray tasks.

Every backend yields `SceneResult`s in scene order, so the records file is the same whatever the
number of workers (apart from latencies). In worker processes an estimator that kills its process
(a signal, `os._exit`) is a recorded miss "process crashed (signal N)" for that scene: the scene
runs again in a fresh worker without it. A worker that dies outside an estimate call ends the run
with a `SceneCrash` naming the scene.
"""
from __future__ import annotations

from typing import Iterator

from common.workers import WorkerDied, describe_exit, ordered_map
from eval.bench.config import BenchmarkConfig, scene_id
from eval.bench.scene import SceneResult, SceneRunner

_runner: SceneRunner | None = None


def _init(config: BenchmarkConfig) -> None:
    global _runner
    _runner = SceneRunner(config)


class SceneCrash(RuntimeError):
    """A worker process died on a scene outside any estimator's call (the message names the scene)."""


def _run(task: tuple[int, dict[str, str]]) -> SceneResult:
    index, crashed = task
    return _runner.run(index, crashed)


def _without_crashed(task: tuple[int, dict[str, str]], died: WorkerDied) -> tuple[int, dict[str, str]] | None:
    """The scene again with the estimator that was running when its worker died left out (None:
    no estimator was running)."""
    index, crashed = task
    if died.note is None or died.note in crashed:
        return None
    return index, {**crashed, died.note: f"process crashed ({describe_exit(died.exitcode)})"}


def run_local(config: BenchmarkConfig, indices: list[int], workers: int,
              isolate: bool = True) -> Iterator[SceneResult]:
    """Scenes in `workers` spawned processes (`common.workers`; one with `workers` <= 1 and
    `isolate`, so that a crash is recorded as with more), or in this process (`workers` <= 1,
    not `isolate`: a crashing estimator then ends the run)."""
    if not indices:
        return
    if workers <= 1 and not isolate:
        runner = SceneRunner(config)
        try:
            for i in indices:
                yield runner.run(i)
        finally:
            runner.close()
        return
    try:
        yield from ordered_map(_run, [(i, {}) for i in indices], workers, initializer=_init, initargs=(config,),
                               libraries=("drjit", "torch"), retry=_without_crashed, isolate=True)
    except WorkerDied as died:
        where = "while starting" if died.item is None else f"on scene {scene_id(config, died.item[0])}"
        raise SceneCrash(f"a worker process died ({describe_exit(died.exitcode)}) {where}"
                         + (f" while {died.note} estimated" if died.note else "")) from None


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

    def result() -> SceneResult:  # the oldest scene's: in scene order
        index, ref = next(iter(pending.items()))
        del pending[index]
        try:
            return ray.get(ref)
        except (ray.exceptions.RayActorError, ray.exceptions.WorkerCrashedError) as err:
            raise SceneCrash(f"a Ray worker died on scene {scene_id(config, index)} ({type(err).__name__}); "
                             "rerun without --ray to record which estimator crashed") from None
    for k, i in enumerate(indices):
        pending[i] = actors[k % len(actors)].run.remote(i)
        if len(pending) >= window:
            yield result()
    while pending:
        yield result()
