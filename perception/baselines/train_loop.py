"""A generic training loop for the baselines: Adam with step decay, loss log and curve, periodic
checkpoints, exact resume, optional validation, progress bar.

`run_training(LoopSpec(...))` writes into `spec.out`: model.pt / config.json / train.json (the
shipped checkpoint, rewritten every `checkpoint_every` steps and at the end), loss_log.jsonl,
loss_curve.png and resume/state.pt (optimizer and progress; not meant to be committed).
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import torch
from torch import nn
from tqdm import tqdm

from perception.baselines.checkpoint import (CheckpointError, load_resume_state, save_checkpoint,
                                             save_resume_state)
from perception.baselines.config_io import config_to_json
from perception.stereopose.train_log import plot_loss_curve
from perception.stereopose.train_log import RunningMeans, append_log, truncate_log

LOG_FILE, CURVE_FILE = "loss_log.jsonl", "loss_curve.png"
Batch = dict[str, torch.Tensor]


@dataclass
class Schedule:
    """Optimisation settings shared by the baselines' train configs."""

    lr: float
    lr_milestones: tuple[float, ...]
    lr_gamma: float
    grad_clip: float
    log_every: int
    checkpoint_every: int
    val_every: int


@dataclass
class LoopSpec:
    """One training run."""

    title: str
    """Shown on the loss curve."""
    model: nn.Module
    config: object
    """The dataclass config saved as config.json (and compared on --resume)."""
    loss: Callable[[nn.Module, Batch], dict[str, torch.Tensor]]
    """(model, batch on device) -> loss terms with 'total' (scalars)."""
    batches: Callable[[int], Iterator[Batch]]
    """start_epoch -> endless iterator of CPU batches."""
    samples_per_epoch: int
    out: Path
    steps: int
    schedule: Schedule
    curve_terms: tuple[str, ...]
    info: dict = field(default_factory=dict)
    """Static part of train.json (command, data spec, seed, ...)."""
    validate: Callable[[nn.Module], dict[str, float]] | None = None
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))
    resume: bool = False
    progress: bool = True
    seed: int = 0


def learning_rate(step: int, total: int, schedule: Schedule) -> float:
    """lr * gamma^(number of milestones, as fractions of `total`, already passed)."""
    return schedule.lr * schedule.lr_gamma ** sum(step >= math.floor(f * total) for f in schedule.lr_milestones)


def _to(batch: Batch, device: torch.device) -> Batch:
    return {k: v.to(device, non_blocking=True) for k, v in batch.items()}


def run_training(spec: LoopSpec) -> dict:
    """Train for `spec.steps` steps; returns the train.json record."""
    s, out = spec.schedule, Path(spec.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(spec.seed)
    model = spec.model.to(spec.device).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=s.lr)
    step, seen, elapsed_before = 0, 0, 0.0
    if spec.resume:
        stored = out / "config.json"
        if not stored.is_file() or stored.read_text() != config_to_json(spec.config):
            raise CheckpointError(f"cannot resume: {stored} is missing or differs from the requested config; "
                                  "rerun with the same options or choose a new --out")
        state = load_resume_state(out)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        torch.set_rng_state(state["torch_rng"])
        step, seen, elapsed_before = int(state["step"]), int(state["samples_seen"]), float(state["elapsed_s"])
        truncate_log(out / LOG_FILE, step)
    elif (out / LOG_FILE).exists():
        (out / LOG_FILE).unlink()
    batches = spec.batches(math.ceil(seen / max(spec.samples_per_epoch, 1)))
    info = {**spec.info, "seed": spec.seed, "device": str(spec.device), "threads": torch.get_num_threads(),
            "torch": torch.__version__, "parameters": sum(p.numel() for p in model.parameters()),
            "total_steps": spec.steps}
    running, recent, last_val = RunningMeans(), deque(maxlen=50), None
    start = time.perf_counter()

    def checkpoint(finished: bool) -> dict:
        elapsed = elapsed_before + time.perf_counter() - start
        final = {k: sum(r[k] for r in recent) / len(recent) for k in recent[0]} if recent else {}
        record = {**info, "steps": step, "samples_seen": seen, "epochs": seen / max(spec.samples_per_epoch, 1),
                  "wall_time_s": elapsed, "step_time_s": elapsed / max(step, 1), "final_losses": final,
                  "final_val": last_val, "finished": finished}
        save_checkpoint(out, model, spec.config, record)
        save_resume_state(out, {"model": model.state_dict(), "optimizer": optimizer.state_dict(),
                                "torch_rng": torch.get_rng_state(), "step": step, "samples_seen": seen,
                                "elapsed_s": elapsed})
        if (out / LOG_FILE).exists():
            plot_loss_curve(out / LOG_FILE, out / CURVE_FILE, spec.title, spec.curve_terms)
        return record

    bar = tqdm(total=spec.steps, initial=step, disable=not spec.progress, dynamic_ncols=True, desc="train")
    try:
        while step < spec.steps:
            batch = _to(next(batches), spec.device)
            lr = learning_rate(step, spec.steps, s)
            for group in optimizer.param_groups:
                group["lr"] = lr
            terms = spec.loss(model, batch)
            optimizer.zero_grad(set_to_none=True)
            terms["total"].backward()
            if s.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), s.grad_clip)
            optimizer.step()
            step += 1
            seen += int(next(iter(batch.values())).shape[0])
            scalars = {k: float(v.detach()) for k, v in terms.items()}
            if not math.isfinite(scalars["total"]):
                raise FloatingPointError(f"non-finite loss at step {step}: {scalars}")
            running.add(scalars)
            recent.append(scalars)
            bar.update(1)
            if step % s.log_every == 0 or step == spec.steps:
                means = running.means()
                running.reset()
                append_log(out / LOG_FILE, {"kind": "train", "step": step, "lr": lr,
                                            "epoch": seen / max(spec.samples_per_epoch, 1),
                                            "time_s": elapsed_before + time.perf_counter() - start, **means})
                bar.set_postfix({k: f"{means[k]:.3g}" for k in spec.curve_terms if k in means})
            if spec.validate is not None and (step % s.val_every == 0 or step == spec.steps):
                model.eval()
                with torch.no_grad():
                    last_val = spec.validate(model)
                model.train()
                append_log(out / LOG_FILE, {"kind": "val", "step": step, **last_val})
            if step % s.checkpoint_every == 0 and step < spec.steps:
                checkpoint(False)
    except KeyboardInterrupt:
        checkpoint(False)
        bar.close()
        raise
    bar.close()
    return checkpoint(True)
