"""The benchmark's pose evaluation on scene renders cached on disk, so that runs which differ only
in their estimators (the ablation's variants) render each scene once.

    records = run_cached(config, out)          # config.grasp must be False; returns out/records.jsonl

Scenes go through the benchmark's own `SceneRunner` and `RecordStore` (same scene ids, seeds,
object filter, records and resume), with a `CachedEnv` in place of the runner's env: its
`reset(seed=s)` reads what the env returned for seed s from `<dir>/seed-<s>.npz`
(`studies.scene_cache`'s scene format: observation arrays, object truth, ground-truth maps when
asked), rendering and storing it on first use. `<dir>` is keyed by the env's arguments and its
effective render settings (not by the code version), under $TGRASP_CACHE_DIR/benchmark_scenes/.
So the records equal a fresh `eval.benchmark.run` of the same config, latencies aside.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from assets.cache import cache_dir
from assets.warm_cache import instances, warm
from eval.bench.config import BenchmarkConfig, scene_count, scene_id
from eval.bench.scene import SceneRunner
from eval.bench.store import RecordStore
from studies.scene_cache import load_scene, render_settings, save_scene


class CachedEnv:
    """`env.reset(seed=...)` served from disk (see the module docstring); no grasp trials."""

    def __init__(self, env, env_kwargs: dict, root: Path | None = None):
        self.env = env
        self.settings = {"env": env_kwargs, **render_settings(env)}
        key = hashlib.sha256(json.dumps(self.settings, sort_keys=True).encode()).hexdigest()[:16]
        self.dir = (Path(root) if root is not None else cache_dir("benchmark_scenes")) / key
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "settings.json").write_text(json.dumps(self.settings, indent=1))
        self.rendered = 0
        """Resets this instance had to render (the others were read from disk)."""

    def path(self, seed: int) -> Path:
        return self.dir / f"seed-{int(seed):010d}.npz"

    def reset(self, seed: int) -> tuple[dict, dict]:
        """(observation dict, info with 'objects' [and 'maps']) of the env's reset with `seed`."""
        path = self.path(seed)
        if not path.exists():
            obs, info = self.env.reset(seed=int(seed))
            save_scene(path, obs, info)
            self.rendered += 1
        return load_scene(path)

    def trial(self, action):
        raise RuntimeError("cached scenes hold no physics state: grasp trials need the live env")

    def close(self) -> None:
        self.env.close()


def cached_runner(config: BenchmarkConfig, root: Path | None = None) -> SceneRunner:
    """The benchmark's scene runner of `config` with its env behind a `CachedEnv`."""
    runner = SceneRunner(config)
    privileged = any(getattr(e, "uses_ground_truth", False) for e in runner.estimators.values())
    runner.env = CachedEnv(runner.env, config.env_kwargs(ground_truth_maps=privileged), root)
    return runner


def run_cached(config: BenchmarkConfig, out: Path, root: Path | None = None) -> Path:
    """Run (or resume) the pose benchmark of `config` into `out` in this process, scenes from the
    render cache; returns the records path. As `eval.benchmark.run`: with `config.objects` the
    scenes are taken in order up to the one that brings the evaluated objects to that count."""
    if config.grasp or config.dataset is not None or getattr(config, "masks", "gt") != "gt":
        raise ValueError("cached scenes serve rendered pose-only runs on the renderer's masks: grasp must be False, "
                         "dataset None and masks 'gt'")
    store = RecordStore(out, config)
    target = config.objects
    try:
        counted = store.evaluated_objects() if target else 0
        pending = [] if target and counted >= target else \
            [i for i in range(scene_count(config)) if scene_id(config, i) not in store.done]
        if not pending:
            return store.records_path
        warm(instances(config.categories, config.split), workers=1, progress=False)
        runner = cached_runner(config, root)
        try:
            for index in pending:
                result = runner.run(index)
                store.add(result.scene, result.records)
                counted += result.evaluated
                if target and counted >= target:
                    break
        finally:
            runner.close()
    finally:
        store.close()
    if target and counted < target:
        print(f"warning: {out} has {counted} of the {target} objects asked for after {config.scenes} scenes",
              file=sys.stderr)
    return store.records_path
