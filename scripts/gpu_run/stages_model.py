"""Stages that train and export: step-time benchmark + training until the deadline, the
<= 25 MB checkpoint export, and the NOCS evaluation of the exported network.
"""
from __future__ import annotations

import json
import shutil
import signal
import time
from pathlib import Path

import torch

from scripts.gpu_run.budget import planned_steps
from scripts.gpu_run.plan import RunPlan

CHECKPOINT_LIMIT_BYTES = 25_000_000
"""docs/design.md §checkpoints: a committed checkpoint is at most 25 MB."""
CHECKPOINT_FILES = ("config.json", "train.json", "loss_log.jsonl", "loss_curve.png")


def configure_torch(device: torch.device) -> None:
    """Fast CUDA settings that leave the results' meaning unchanged: cuDNN autotuning, TF32 matmuls."""
    if device.type == "cuda":
        torch.backends.cudnn.benchmark = True
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True


def _sigterm_as_interrupt(*_) -> None:
    raise KeyboardInterrupt  # the trainer checkpoints on KeyboardInterrupt


def pick_config(plan: RunPlan, device: torch.device):
    """(config, step benchmark, notes): the first preset of `plan.configs` whose training step at its
    own batch size fits the device's memory, with the plan's overrides and loader workers."""
    from studies.speed.stereopose_speed import time_train_step
    from perception.stereopose.config import apply_overrides, get_config

    notes = []
    for name in plan.configs:
        config = apply_overrides(get_config(name), [*plan.overrides, f"train.workers={plan.loader_workers}"])
        try:
            bench = time_train_step(config, config.train.batch_size, repeats=plan.bench_repeats,
                                    warmup=plan.bench_warmup, device=str(device))
            return config, bench, notes
        except torch.cuda.OutOfMemoryError as err:
            notes.append(f"config {name!r} at batch {config.train.batch_size} does not fit: {str(err)[:200]}")
        finally:
            if device.type == "cuda":
                torch.cuda.empty_cache()
    raise RuntimeError("no config fits the device: " + "; ".join(notes))


def train_until_deadline(plan: RunPlan, deadline: float) -> dict:
    """Benchmark the step, plan the steps that fit before the deadline, train (stopping on time)."""
    from perception.stereopose.config import apply_overrides
    from perception.stereopose.training_task import TrainRun, train

    signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    device = torch.device(plan.device)
    configure_torch(device)
    config, bench, notes = pick_config(plan, device)
    seconds = deadline - time.time() - plan.train_margin_s
    steps = planned_steps(seconds, bench["step_s_mean"], plan.step_safety, plan.max_steps)
    val_every = max(1, steps // plan.val_passes)
    config = apply_overrides(config, [f"train.val_every={val_every}", "train.val_batches=4"])
    figures = {"config": config.name, "config_notes": notes, "step_benchmark": bench, "planned_steps": steps,
               "train_seconds_budget": seconds}
    Path(plan.out_path("stages")).mkdir(parents=True, exist_ok=True)
    plan.out_path("stages", "train_benchmark.json").write_text(json.dumps(figures, indent=1))
    val_data = plan.path("test_data") if plan.path("test_data", "manifest.json").is_file() else None
    run = TrainRun(config=config, data=plan.path("train_data"), out=plan.path("train"), steps=steps, seed=plan.seed,
                   device=device, val_data=val_data, progress=False,
                   command=f"scripts/gpu_run.sh (stage train, config {config.name}, {steps} planned steps)",
                   max_seconds=max(seconds, 1.0))
    record = train(run)
    figures.update(steps=record["steps"], epochs=record["epochs"], wall_time_s=record["wall_time_s"],
                   stop_reason=record["stop_reason"], final_losses=record["final_losses"],
                   train_step_s_observed=record["wall_time_s"] / max(record["steps"], 1))
    return figures


def export_checkpoint(plan: RunPlan, deadline: float) -> dict:
    """OUT/checkpoint: the trained network as fp32 when it fits CHECKPOINT_LIMIT_BYTES, else as the
    int8 export (perception.training.export), with config.json, train.json, the loss log and curve;
    train.json and loss_curve.png also at OUT's top level."""
    from perception.stereopose.checkpoint import load_state_dict
    from perception.training.export import pack_int8

    source, target = plan.path("train"), plan.out_path("checkpoint")
    target.mkdir(parents=True, exist_ok=True)
    state = load_state_dict(source)
    torch.save(state, target / "model.pt")
    kind = "fp32"
    if (target / "model.pt").stat().st_size > CHECKPOINT_LIMIT_BYTES:
        torch.save(pack_int8(state), target / "model.pt")
        kind = "int8 per-channel (perception.training.export; load_model reads it back as fp32)"
    for name in CHECKPOINT_FILES:
        if (source / name).is_file():
            shutil.copy2(source / name, target / name)
    for name in ("train.json", "loss_curve.png"):
        if (source / name).is_file():
            shutil.copy2(source / name, plan.out_path(name))
    info = json.loads((source / "train.json").read_text())
    (target / "EXPORT.md").write_text(
        f"# StereoPose '{info['config']}' checkpoint from scripts/gpu_run.sh\n\nmodel.pt: {kind}; "
        f"{info['steps']} steps on {info['device']} ({info.get('stop_reason', '')}).\n"
        "Load: `perception.stereopose.checkpoint.load_model(DIR)` (an int8 model.pt comes back as fp32), "
        "or `make_estimator('stereopose', checkpoint=DIR)`.\n")
    return {"kind": kind.split()[0], "bytes": (target / "model.pt").stat().st_size,
            "fp32_bytes": sum(t.numel() * t.element_size() for t in state.values()),
            "steps": info["steps"], "limit_bytes": CHECKPOINT_LIMIT_BYTES}


@torch.no_grad()
def forward_ms_per_object(model, batch_sizes: tuple[int, ...], device: torch.device, repeats: int = 10) -> dict:
    """Network forward milliseconds per object at each batch size (random inputs, eval mode, synced)."""
    from studies.speed.stereopose_speed import random_batch

    out = {}
    for b in batch_sizes:
        batch = random_batch(model.config, b, torch.Generator().manual_seed(0), device)
        for k in range(repeats + 2):
            if k == 2:
                if device.type == "cuda":
                    torch.cuda.synchronize()
                start = time.perf_counter()
            model.forward_batch(batch)
        if device.type == "cuda":
            torch.cuda.synchronize()
        out[str(b)] = 1000 * (time.perf_counter() - start) / (repeats * b)
    return out


def evaluate_nocs(plan: RunPlan, deadline: float) -> dict:
    """NOCS error on the test shards of the exported network and of the fp32 one it came from,
    and the network's forward time per object."""
    from perception.stereopose.checkpoint import load_model
    from perception.stereopose.evaluate_nocs import evaluate_directory

    device = torch.device(plan.device)
    configure_torch(device)
    exported = plan.out_path("checkpoint")
    results = {}
    for name, directory in (("exported", exported), ("trained_fp32", plan.path("train"))):
        model = load_model(directory, device)
        results[name] = evaluate_directory(model, plan.path("test_data"), device, batch_size=16, seed=0,
                                           max_samples=plan.nocs_samples)
    results["forward_ms_per_object"] = forward_ms_per_object(model, (1, 8), device)
    results["export_changes_front_l1_by"] = results["exported"]["front_l1"] - results["trained_fp32"]["front_l1"]
    plan.out_path("eval").mkdir(parents=True, exist_ok=True)
    plan.out_path("eval", "nocs_eval.json").write_text(json.dumps(results, indent=1))
    return {"samples": results["exported"]["samples"], "front_l1": results["exported"]["front_l1"],
            "back_l1": results["exported"].get("back_l1"), "fp32_front_l1": results["trained_fp32"]["front_l1"],
            "export_changes_front_l1_by": results["export_changes_front_l1_by"],
            "forward_ms_per_object": results["forward_ms_per_object"]}
