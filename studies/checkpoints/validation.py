"""One checkpoint of any registered estimator, scored on validation scenes of train instances.

    rows, render = validation_rows("stereopose", "assets/checkpoints/stereopose_cpu", ("bottle", "mug"),
                                   objects=100, kind="mixed")
    table = score_table(rows)        # {category: {"3D25", "3D50", "10deg5cm", "10deg10cm", ...}, "mean": {...}}

The scenes are `studies.scene_cache`'s validation scenes (seed stream VALIDATION_SEED, cached,
rendered as the checkpoint was trained, its render_settings.json, with the ground-truth maps so
the diagnoses read the same renders), the objects those the pose
evaluation counts (>= `min_pixels` first-hit pixels in both views). The estimator runs through
its public `estimate` and its poses are ranked by their own `score`, as the benchmark ranks them,
so a StereoPose and a KeyPose checkpoint are measured alike on the same objects.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from assets import SYMMETRIC
from perception.training.checkpoint import weights_digest
from studies.harness import evaluated_objects
from studies.stereopose.validate import ap_table

MIN_PIXELS = 150
"""Pixels an object needs in each view to be evaluated (as the benchmark's pose evaluation)."""


def object_row(estimate, o: dict, category: str) -> dict:
    """The validation figures of one estimate (None: no pose) against the truth `o`."""
    from studies.baselines.diagnose_points_object import pose_figures

    base = {"category": category, "slot": o["slot"], "instance": o["instance"]}
    if estimate is None:
        return {**base, "solved": False}
    symmetric = bool(SYMMETRIC[category] or not o["handle_visible"])
    scale = float(np.linalg.norm(estimate.extents))
    figures = pose_figures(estimate.R, estimate.t, estimate.extents, scale, o, symmetric)
    ratio = (np.asarray(estimate.extents, float) / np.asarray(o["extents"], float)).tolist()
    return {**base, **figures, "score": float(estimate.score), "extents_ratio": ratio}


def validation_rows(estimator_name: str, checkpoint: str | Path, categories: tuple[str, ...], objects: int,
                    kind: str = "single", seed: int | None = None, max_scenes: int = 400,
                    min_pixels: int = MIN_PIXELS, device: str = "cpu",
                    render_items: tuple[str, ...] = ()) -> tuple[list[dict], dict]:
    """(one row per validation object, {category: render settings}) of `checkpoint` run as
    `estimator_name`, `objects` objects per category from scenes of `kind` (scene_cache.SCENE_KINDS),
    rendered as the checkpoint was trained with `render_items` ('FIELD=VALUE' RenderConfig
    overrides, e.g. 'denoise_quality=fast') on top."""
    from perception import Observation, make_estimator
    from studies.scene_cache import (VALIDATION_SEED, SceneSource, only_category, render_choice,
                                     scene_categories, scene_records)

    estimator = make_estimator(estimator_name, checkpoint=str(checkpoint), device=device)
    spp, render = render_choice(checkpoint, None, list(render_items), True)
    rows: list[dict] = []
    settings: dict = {}
    for category in categories:
        def records_of(obs_dict: dict, info: dict, c: str = category) -> list[dict]:
            estimates = {e.slot: e for e in estimator.estimate(Observation.from_dict(obs_dict))}
            return [object_row(estimates.get(o["slot"]), o, c)
                    for o in evaluated_objects(obs_dict, only_category(info, c), min_pixels)]
        source = SceneSource("train", scene_categories(kind, category), VALIDATION_SEED if seed is None else seed,
                             spp=spp, ground_truth_maps=True, render=render)
        part, settings[category] = scene_records(source, objects, max_scenes, records_of)
        rows += part
    return rows, settings


def score_table(rows: list[dict]) -> dict:
    """Table I's AP columns (percent) per category and their mean, the poses ranked by their score."""
    return ap_table(rows, "estimate", rank=lambda row, _: row["score"])


def paired_difference(rows_a: list[dict], rows_b: list[dict], column: str = "10deg5cm", n_boot: int = 1000,
                      seed: int = 0) -> dict:
    """Mean-over-categories AP of b minus a with a paired bootstrap 95 % interval (objects resampled
    within each category, the same draws for both); rows must list the same objects in one order."""
    keys = [(r["category"], r["instance"], r["slot"]) for r in rows_a]
    if keys != [(r["category"], r["instance"], r["slot"]) for r in rows_b]:
        raise ValueError("the two row lists do not measure the same objects in the same order")
    rng = np.random.default_rng(seed)
    by_category: dict[str, list[int]] = {}
    for i, (category, _, _) in enumerate(keys):
        by_category.setdefault(category, []).append(i)
    draws = []
    for _ in range(n_boot):
        picked = [int(i) for idx in by_category.values() for i in rng.choice(idx, len(idx))]
        a, b = [rows_a[i] for i in picked], [rows_b[i] for i in picked]
        draws.append(score_table(b)["mean"][column] - score_table(a)["mean"][column])
    point = score_table(rows_b)["mean"][column] - score_table(rows_a)["mean"][column]
    low, high = np.percentile(draws, [2.5, 97.5])
    return {"column": column, "difference": float(point), "ci95": [float(low), float(high)], "n_boot": n_boot}



def cached_rows(cache: Path, estimator_name: str, checkpoint: str | Path, categories: tuple[str, ...], objects: int,
                kinds: tuple[str, ...] = ("single", "mixed"), render_items: tuple[str, ...] = ()) -> list[dict]:
    """`validation_rows` of every scene kind in `kinds` (each row marked with its "kind"), read back
    from `cache` when these weights were measured so before (under the same `render_items`)."""
    import hashlib
    import json

    from common.atomic import atomic_write_text
    from eval.records import jsonable

    render = f"-{hashlib.sha256(repr(sorted(render_items)).encode()).hexdigest()[:8]}" if render_items else ""
    name = f"{estimator_name}-{weights_digest(checkpoint)}-{'_'.join(categories)}-{objects}-{'_'.join(kinds)}{render}.json"
    path = Path(cache) / name
    if path.is_file():
        return json.loads(path.read_text())["rows"]
    rows = []
    for kind in kinds:
        part, _ = validation_rows(estimator_name, checkpoint, categories, objects, kind, render_items=render_items)
        rows += [{**r, "kind": kind} for r in part]
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(jsonable({"checkpoint": str(checkpoint), "estimator": estimator_name,
                                                 "render_items": list(render_items), "rows": rows})))
    return rows
