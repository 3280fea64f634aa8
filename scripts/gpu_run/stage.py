"""Run one stage of a GPU run in this process (the orchestrator starts one process per stage).

    python -m scripts.gpu_run.stage NAME --plan OUT/plan.json --deadline EPOCH_SECONDS

Writes the stage's figures to OUT/stages/NAME.json; exits non-zero (with the error printed)
when the stage fails.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from common.atomic import atomic_write_text
from scripts.gpu_run.plan import RunPlan


def stage_functions() -> dict:
    """Stage name -> function(plan, deadline) -> figures (imported lazily: the heavy packages)."""
    from scripts.gpu_run import stages_data, stages_eval, stages_model

    return {"collision": stages_data.warm_collision, "render": stages_data.time_rendering,
            "test_data": lambda plan, deadline: stages_data.render_shards(plan, "test", deadline),
            "train_data": lambda plan, deadline: stages_data.render_shards(plan, "train", deadline),
            "train": stages_model.train_until_deadline, "export": stages_model.export_checkpoint,
            "nocs_eval": stages_model.evaluate_nocs, "pose_eval": stages_eval.evaluate_poses,
            "score": stages_eval.score_poses}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m scripts.gpu_run.stage", description=__doc__.splitlines()[0])
    parser.add_argument("name")
    parser.add_argument("--plan", type=Path, required=True)
    parser.add_argument("--deadline", type=float, required=True, help="time.time() by which the stage must end")
    args = parser.parse_args(argv)
    plan = RunPlan.from_json(args.plan.read_text())
    functions = stage_functions()
    if args.name not in functions:
        parser.error(f"unknown stage {args.name!r}; expected one of {', '.join(functions)}")
    if plan.torch_threads:
        import torch

        torch.set_num_threads(plan.torch_threads)
    start = time.time()
    figures = functions[args.name](plan, args.deadline)
    figures["stage_seconds"] = time.time() - start
    out = plan.out_path("stages")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / f"{args.name}.json", json.dumps(figures, indent=1, default=str))
    print(f"stage {args.name} done in {figures['stage_seconds']:.1f} s")
    return figures


if __name__ == "__main__":
    main()
