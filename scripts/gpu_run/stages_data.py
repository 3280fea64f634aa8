"""Stages that render: collision hulls, render timing, StereoPose shards (test set, training set).

Each function takes the run's plan and its deadline (time.time() seconds) and returns the figures
the stage reports (written to OUT/stages/NAME.json by `scripts.gpu_run.stage`).
"""
from __future__ import annotations

import os
import time
import warnings

import numpy as np

from common.workers import ordered_map
from scripts.gpu_run.plan import RunPlan


def backend_for(plan: RunPlan) -> tuple[str, str]:
    """(Mitsuba backend name to render with, note): the plan's, or "auto"'s choice when the
    requested one cannot work (the note says why)."""
    from envs.backend import select_backend

    try:
        return select_backend(plan.render_backend).name, ""
    except RuntimeError as err:
        choice = select_backend("auto")
        note = f"{err}; rendering with {choice.name} instead"
        warnings.warn(note, RuntimeWarning, stacklevel=2)
        return choice.name, note


def collision_assets(plan: RunPlan) -> list[tuple[str, str, int]]:
    """(category, split, index) of every instance the run's scenes can draw."""
    from assets import DEFAULT_COUNTS

    return [(c, split, i) for split in ("train", "test") for c in plan.categories
            for i in range(plan.instances or DEFAULT_COUNTS[split])]


def _decompose(item: tuple[str, str, int]) -> bool:
    from assets import collision_mesh, make_asset

    return collision_mesh(make_asset(*item)).cache_hit


def warm_collision(plan: RunPlan, deadline: float) -> dict:
    """V-HACD hulls of every instance, in parallel on all cores (they are cached on disk, so the
    rendering workers later find them instead of each decomposing the same mesh)."""
    items = collision_assets(plan)
    start = time.perf_counter()
    workers = 1 if plan.datagen_workers == 1 else max(1, min(os.cpu_count() or 1, len(items)))
    hits = 0
    hits = sum(ordered_map(_decompose, items, workers))
    return {"instances": len(items), "cache_hits": int(hits), "workers": workers,
            "seconds": time.perf_counter() - start}


def sample_specs(plan: RunPlan, n: int, seed: int) -> list:
    """`n` physics-settled random test-split scenes at the plan's image size."""
    from envs.camera import Intrinsics
    from physics.world import PhysicsWorld
    from envs.scene_sampler import SceneSampling, compose_scene, sample_assets

    sampling = SceneSampling(categories=plan.categories, split="test", num_objects=plan.num_objects,
                             instances=plan.instances)
    intrinsics = Intrinsics(plan.image_size[0], plan.image_size[1], plan.fx)
    world, specs = PhysicsWorld(), []
    try:
        for i in range(n):
            rng = np.random.default_rng([seed, i])
            assets = sample_assets(rng, sampling)
            world.reset(assets, rng)
            poses = [world.object_pose(k) for k in range(len(assets))]
            specs.append(compose_scene(rng, assets, poses, intrinsics, sampling))
    finally:
        world.close()
    return specs


def time_rendering(plan: RunPlan, deadline: float) -> dict:
    """Seconds per full observation (RGB pair, active-stereo IR pair + matching, ground-truth
    maps) and per RGB view, over `plan.render_observations` scenes after one warm-up scene."""
    from envs.mitsuba_scene import RenderConfig
    from envs.renderer import StereoRenderer

    backend, note = backend_for(plan)
    specs = sample_specs(plan, plan.render_observations + 1, seed=7)
    width, height = plan.image_size
    config = RenderConfig(width=width, height=height) if plan.render_spp is None else \
        RenderConfig(width=width, height=height, spp=plan.render_spp)
    renderer = StereoRenderer(config, sensor="active_stereo", backend=backend)
    start = time.perf_counter()
    renderer.render(specs[0])
    warmup = time.perf_counter() - start
    rows = []
    for spec in specs[1:]:
        if time.time() > deadline - 5:
            break
        start = time.perf_counter()
        out = renderer.render(spec)
        rows.append({"observation": time.perf_counter() - start, **out.timings})
    mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]} if rows else {}
    return {"backend": renderer.backend, "backend_note": note, "image": [width, height], "spp": config.spp,
            "ir_spp": config.ir_spp, "render_config": {k: v for k, v in vars(config).items()
                                                       if isinstance(v, (bool, int, float, str))},
            "observations": len(rows), "warmup_s": warmup,
            "render_s_per_observation": mean.get("observation"),
            "render_s_per_view": 0.5 * (mean["rgb_left"] + mean["rgb_right"]) if rows else None,
            "mean_stage_s": mean, "per_observation": rows}


def datagen_config(plan: RunPlan, split: str, seed: int):
    """The DatagenConfig of the run's shards."""
    from perception.stereopose.crop_samples import DatagenConfig

    width, height = plan.image_size
    spp = {} if plan.datagen_spp is None else {"spp": plan.datagen_spp}
    return DatagenConfig(split=split, categories=plan.categories, seed=seed, crop_size=plan.crop_size, width=width,
                         height=height, fx=plan.fx, num_objects=plan.num_objects, min_pixels=plan.min_pixels,
                         scenes_per_shard=plan.scenes_per_shard, instances=plan.instances, **spp)


def render_shards(plan: RunPlan, split: str, deadline: float) -> dict:
    """Render the test shards (a fixed number of scenes) or the training shards (the plan's
    number, or until the orchestrator stops the stage at its deadline: every finished shard is
    already in the manifest, so what was rendered is kept)."""
    from perception.stereopose.datagen import generate

    backend, note = backend_for(plan)
    if split == "test":
        scenes, seed, out = plan.test_scenes, plan.test_seed, plan.path("test_data")
    else:
        scenes, seed, out = plan.train_scenes or 1_000_000, plan.seed, plan.path("train_data")
    workers = max(1, min(plan.datagen_workers, scenes))
    manifest = generate(datagen_config(plan, split, seed), scenes, out, workers, backend)
    return {"backend": backend, "backend_note": note, "workers": workers, "scenes": scenes,
            "samples": sum(s["samples"] for s in manifest["shards"]), "seconds": manifest["seconds"]}
