"""The training loop: Adam with step decay, loss log + curve, checkpoints, resume, validation.

`train(TrainRun(...))` writes into `run.out`: model.pt / config.json / train.json (the shipped
checkpoint, rewritten every `checkpoint_every` steps and at the end), loss_log.jsonl,
loss_curve.png, and resume/state.pt (optimizer and progress; not meant to be committed).
With `max_seconds` the run also ends, checkpointed, once that much wall time has passed
(train.json: "stop_reason": "time limit", "finished": false; --resume continues it).
"""
from __future__ import annotations

import json
import math
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import torch
from tqdm import tqdm

from perception.stereopose.checkpoint import (TRAIN_FILE, CheckpointError, load_config, load_resume_state, save_checkpoint,
                                              save_resume_state)
from perception.stereopose.config import StereoPoseConfig, TrainConfig
from perception.stereopose.data import ShardDataset, batch_to, make_loader
from perception.stereopose.evaluate_nocs import evaluate_batches
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet, count_parameters
from perception.stereopose.train_log import RunningMeans, append_log, plot_loss_curve, truncate_log

LOG_FILE, CURVE_FILE = "loss_log.jsonl", "loss_curve.png"


@dataclass
class TrainRun:
    """One training invocation (what the CLI parsed)."""

    config: StereoPoseConfig
    data: Path
    out: Path
    steps: int
    seed: int = 0
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))
    val_data: Path | None = None
    resume: bool = False
    progress: bool = True
    command: str = ""
    max_seconds: float | None = None
    """Wall-clock limit of this invocation (s): the run ends, logged and checkpointed, after the step
    during which it passes; None = no limit."""


def learning_rate(step: int, total_steps: int, train: TrainConfig) -> float:
    """Step decay: lr * gamma^(number of milestones, as fractions of total_steps, already passed)."""
    passed = sum(step >= math.floor(f * total_steps) for f in train.lr_milestones)
    return train.lr * train.lr_gamma ** passed


def epipolar_scale(step: int, total_steps: int, train: TrainConfig) -> float:
    """Warm-up of the epipolar weight: 0 before `epipolar_start`, then a linear ramp to 1."""
    start, ramp = train.epipolar_start * total_steps, train.epipolar_ramp * total_steps
    if step < start:
        return 0.0
    return 1.0 if ramp <= 0 else min(1.0, (step - start + 1) / ramp)


def _validation(model: StereoPoseNet, loss_fn: StereoPoseLoss, run: TrainRun) -> dict:
    t = run.config.train
    dataset = ShardDataset(run.val_data, run.config, seed=run.seed, shuffle=False, augment=False,
                           max_samples=t.val_batches * t.batch_size)
    result = evaluate_batches(model, make_loader(dataset, t.batch_size, 0), run.device, loss_fn)
    record = dict(result["losses"])
    for surface in model.surfaces:
        record[f"nocs_l1_{surface}"] = result[f"{surface}_l1"]
    return record


def _check_resume_config(run: TrainRun) -> None:
    try:
        stored = load_config(run.out)
    except CheckpointError as err:
        raise CheckpointError(f"cannot resume from {run.out}: {err}") from err
    if stored.to_dict() != run.config.to_dict():
        raise CheckpointError(f"cannot resume: {run.out}/config.json differs from the requested config; "
                              "rerun with the same --config/--set options or choose a new --out")


def train(run: TrainRun) -> dict:
    """Train `run.config` on `run.data` for `run.steps` steps; returns the train.json record."""
    cfg, t = run.config, run.config.train
    run.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(run.seed)
    model = StereoPoseNet(cfg).to(run.device).train()
    loss_fn = StereoPoseLoss(cfg.loss, cfg.model.crop_size, cfg.model.back_view)
    optimizer = torch.optim.Adam(model.parameters(), lr=t.lr)
    dataset = ShardDataset(run.data, cfg, seed=run.seed, shuffle=True, augment=True, repeat=True)
    step, samples_seen, elapsed_before, commands = 0, 0, 0.0, [run.command]
    if run.resume:
        _check_resume_config(run)
        state = load_resume_state(run.out)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        torch.set_rng_state(state["torch_rng"])
        step, samples_seen, elapsed_before = int(state["step"]), int(state["samples_seen"]), float(state["elapsed_s"])
        dataset.start_epoch = math.ceil(samples_seen / dataset.manifest.samples)
        truncate_log(run.out / LOG_FILE, step)
        previous = run.out / TRAIN_FILE
        if previous.is_file():
            commands = json.loads(previous.read_text()).get("commands", []) + commands
    elif (run.out / LOG_FILE).exists():
        (run.out / LOG_FILE).unlink()
    val_spec = ShardDataset(run.val_data, cfg).manifest.spec() if run.val_data else None
    batches = iter(make_loader(dataset, t.batch_size, t.workers))
    info = {"command": run.command, "commands": commands, "config": cfg.name, "data": dataset.manifest.spec(), "val_data": val_spec,
            "seed": run.seed, "device": str(run.device), "threads": torch.get_num_threads(),
            "torch": torch.__version__, "parameters": count_parameters(model), "total_steps": run.steps}
    running, recent = RunningMeans(), deque(maxlen=max(50, t.log_every))
    last_val: dict | None = None
    stop_reason = "interrupted"
    start = time.perf_counter()

    def record(finished: bool) -> dict:
        elapsed = elapsed_before + time.perf_counter() - start
        final = {k: sum(r[k] for r in recent) / len(recent) for k in recent[0]} if recent else {}
        return {**info, "steps": step, "samples_seen": samples_seen,
                "epochs": samples_seen / dataset.manifest.samples, "wall_time_s": elapsed,
                "final_losses": final, "final_val": last_val, "finished": finished,
                "stop_reason": "steps" if finished else stop_reason}

    def checkpoint(finished: bool) -> dict:
        rec = record(finished)
        save_checkpoint(run.out, model, rec)
        save_resume_state(run.out, {"model": model.state_dict(), "optimizer": optimizer.state_dict(),
                                    "torch_rng": torch.get_rng_state(), "step": step,
                                    "samples_seen": samples_seen, "elapsed_s": rec["wall_time_s"]})
        if (run.out / LOG_FILE).exists():
            plot_loss_curve(run.out / LOG_FILE, run.out / CURVE_FILE, f"StereoPose '{cfg.name}'")
        return rec

    bar = tqdm(total=run.steps, initial=step, disable=not run.progress, dynamic_ncols=True, desc="train")
    try:
        while step < run.steps:
            batch = batch_to(next(batches), run.device)
            lr = learning_rate(step, run.steps, t)
            for group in optimizer.param_groups:
                group["lr"] = lr
            loss_fn.epipolar_scale = epipolar_scale(step, run.steps, t)
            terms = loss_fn(model.forward_batch(batch), batch)
            optimizer.zero_grad(set_to_none=True)
            terms["total"].backward()
            if t.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), t.grad_clip)
            optimizer.step()
            step += 1
            samples_seen += int(batch["category"].shape[0])
            scalars = {k: float(v.detach()) for k, v in terms.items()}
            if not math.isfinite(scalars["total"]):
                raise FloatingPointError(f"non-finite loss at step {step}: {scalars}")
            running.add(scalars)
            recent.append(scalars)
            bar.update(1)
            out_of_time = run.max_seconds is not None and time.perf_counter() - start >= run.max_seconds
            if step % t.log_every == 0 or step == run.steps or out_of_time:
                means = running.means()
                running.reset()
                append_log(run.out / LOG_FILE, {"kind": "train", "step": step, "lr": lr,
                                                "epipolar_scale": loss_fn.epipolar_scale,
                                                "epoch": samples_seen / dataset.manifest.samples,
                                                "time_s": elapsed_before + time.perf_counter() - start, **means})
                bar.set_postfix({k: f"{means[k]:.3g}" for k in ("total", "nocs", "chamfer", "epipolar")})
            if run.val_data and (step % t.val_every == 0 or step == run.steps):
                last_val = _validation(model, loss_fn, run)
                append_log(run.out / LOG_FILE, {"kind": "val", "step": step, **last_val})
            if out_of_time and step < run.steps:
                stop_reason = "time limit"
                break
            if step % t.checkpoint_every == 0 and step < run.steps:
                checkpoint(False)
    except KeyboardInterrupt:
        checkpoint(False)
        bar.close()
        raise
    bar.close()
    return checkpoint(step >= run.steps)
