"""Stages of the pose evaluation: render fixed test scenes and run the exported StereoPose on them
(records committed per scene, so a stage stopped at its deadline keeps what it finished), then
score whatever was recorded.
"""
from __future__ import annotations

from pathlib import Path

from scripts.gpu_run.plan import RunPlan


def eval_settings(plan: RunPlan):
    """The pose evaluation's settings: StereoPose from the exported checkpoint, fixed seed."""
    from perception.stereopose.evaluate import EvalSettings

    return EvalSettings(estimators=("stereopose",), checkpoint=str(plan.path("exported_fp32")), device=plan.device,
                        image_size=tuple(plan.image_size), spp=plan.eval_spp, seed=plan.seed, sensor="none",
                        min_pixels=plan.eval_min_pixels)


def pose_root(plan: RunPlan) -> Path:
    return plan.out_path("eval", "pose")


def evaluate_poses(plan: RunPlan, deadline: float) -> dict:
    """`plan.eval_objects` test objects per split of `plan.eval_splits` (scenes in order)."""
    from perception.stereopose.evaluate import evaluate_split

    settings = eval_settings(plan)
    for split in plan.eval_splits:
        evaluate_split(settings, split, plan.eval_objects, pose_root(plan), workers=plan.eval_workers)
    return {"splits": list(plan.eval_splits), "objects_per_split": plan.eval_objects}


def score_poses(plan: RunPlan, deadline: float) -> dict:
    """Score the recorded splits (eval.score tables and curves per split, summary.json/.md) and
    return the headline columns and StereoPose's ms per object."""
    from eval.bench_store import RecordStore
    from perception.stereopose.evaluate import benchmark_config, summarize

    settings, root = eval_settings(plan), pose_root(plan)
    splits = []
    for split in plan.eval_splits:
        if (root / split / "records.jsonl").is_file():
            RecordStore(root / split, benchmark_config(settings, split))  # drops a scene cut short
            if (root / split / "records.jsonl").stat().st_size > 0:
                splits.append(split)
    if not splits:
        raise RuntimeError(f"no pose records under {root}")
    summary = summarize(root, splits)
    timings = [summary["timings"][s].get("stereopose", {}) for s in splits]
    objects = sum(t.get("objects", 0) for t in timings)

    def weighted(key: str) -> float | None:
        rows = [(t[key], t["objects"]) for t in timings if key in t]
        return sum(v * n for v, n in rows) / sum(n for _, n in rows) if rows else None

    return {"splits": splits, "objects": objects,
            "misses": sum(t.get("misses", 0) for t in timings),
            "network_ms_per_object": weighted("network_ms_per_object"),
            "solver_ms_per_object": weighted("solver_ms_per_object"),
            "latency_ms_per_object": weighted("latency_ms_per_object"),
            "metrics": {s: summary["splits"][s].get("stereopose", {}) for s in splits}}
