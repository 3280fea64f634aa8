"""Stages of the pose evaluation: render fixed test scenes and run the exported StereoPose on them
(records committed per scene, so a stage stopped at its deadline keeps what it finished), then
score whatever was recorded.
"""
from __future__ import annotations

from pathlib import Path

from scripts.gpu_run.plan import RunPlan


def eval_config(plan: RunPlan):
    """The pose evaluation's benchmark configuration: StereoPose from the exported checkpoint,
    fixed seed, stereo RGB only, `plan.eval_objects` objects per split, no grasps."""
    from eval.bench.config import BenchmarkConfig

    kwargs = {"checkpoint": str(plan.out_path("checkpoint")), "device": plan.device}
    return BenchmarkConfig(estimators=("stereopose",), estimator_kwargs={"stereopose": kwargs}, split="test",
                           scenes=10000, objects=plan.eval_objects, seed=plan.seed, image_size=tuple(plan.image_size),
                           spp=plan.eval_spp, depth_sensor="none", min_visible_pixels=plan.eval_min_pixels,
                           grasp=False, qualitative=0)


def pose_root(plan: RunPlan) -> Path:
    return plan.out_path("eval", "pose")


def evaluate_poses(plan: RunPlan, deadline: float) -> dict:
    """`plan.eval_objects` test objects per split of `plan.eval_splits` (scenes in order)."""
    from eval.benchmark import run_splits

    run_splits(eval_config(plan), list(plan.eval_splits), pose_root(plan), workers=plan.eval_workers,
               progress=False)
    return {"splits": list(plan.eval_splits), "objects_per_split": plan.eval_objects}


def score_poses(plan: RunPlan, deadline: float) -> dict:
    """Score the recorded splits (eval.score tables and curves per split, summary.json/.md) and
    return the headline columns and StereoPose's ms per object."""
    import dataclasses
    import json

    from eval.bench.store import RecordStore
    from eval.benchmark import summarize_splits
    from eval.score import SPLITS

    config, root = eval_config(plan), pose_root(plan)
    splits = {}
    for split in plan.eval_splits:
        if (root / split / "records.jsonl").is_file():
            # opening the store drops the records of a scene cut short
            store = RecordStore(root / split, dataclasses.replace(config, categories=SPLITS[split]))
            if store.records_path.stat().st_size > 0:
                splits[split] = store.records_path
    if not splits:
        raise RuntimeError(f"no pose records under {root}")
    summarize_splits(config, splits, root, "all")
    summary = json.loads((root / "summary.json").read_text())
    timings = [summary["timings"][s].get("stereopose", {}) for s in splits]
    objects = sum(t.get("objects", 0) for t in timings)

    def weighted(key: str) -> float | None:
        rows = [(t[key], t["objects"]) for t in timings if key in t]
        return sum(v * n for v, n in rows) / sum(n for _, n in rows) if rows else None

    return {"splits": list(splits), "objects": objects,
            "misses": sum(t.get("misses", 0) for t in timings),
            "network_ms_per_object": weighted("network_ms_per_object"),
            "solver_ms_per_object": weighted("solver_ms_per_object"),
            "latency_ms_per_object": weighted("latency_ms_per_object"),
            "metrics": {s: summary["splits"][s].get("stereopose", {}) for s in splits}}
