"""The one training loop: Adam with step decay, loss log and curve, periodic checkpoints, exact
resume, optional validation and wall-clock limit, progress bar.

    record = run_training(TrainRun(config, data, out, steps), build)   # build: TrainRun -> ModelTraining

`run_training` writes into `run.out`: model.pt / config.json / train.json (the shipped checkpoint,
rewritten every `train.checkpoint_every` steps and at the end), loss_log.jsonl, loss_curve.png
and resume/state.pt (optimizer, RNG and progress; not meant to be committed); with
`train.snapshot_every` also a copy of the checkpoint every that many steps under
snapshots/step-NNNNNN/ (the learning curve's points). train.json's "lineage" lists every stage
that led to the weights (`perception.training.lineage`). Every file is
replaced atomically, so a kill -9 loses at most one checkpoint interval and `resume=True`
continues from the last checkpoint. With `max_seconds` the run also ends, checkpointed, once that
much wall time has passed (train.json: "stop_reason": "time limit", "finished": false).

Exact resume: the data come epoch by epoch (`ModelTraining.batches(epoch)`, a pure function of
the epoch), and the state holds the epoch, the batches of it already trained on, the optimizer,
the torch RNG and the running loss means; a resumed run re-reads the epoch's first batches (at
most one epoch of data loading) and then trains on exactly the batches, with exactly the state,
that the uninterrupted run would have: the weights come out bit-identical. `resume=True` on a
run that already reached `run.steps` changes nothing and returns its train.json.
"""
from __future__ import annotations

import json
import math
import subprocess
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from itertools import islice
from typing import Callable, Iterable

import torch
from torch import nn
from tqdm import tqdm

from envs.render_settings import generator_render_settings, write_render_settings
from perception.training.batches import Batch, LossFn, batch_to
from perception.training.checkpoint import (TRAIN_FILE, CheckpointError, load_config, load_resume_state,
                                            load_state_dict, save_checkpoint, save_resume_state, weights_digest)
from perception.training.config import RunConfig, TrainConfig
from perception.training.lineage import checkpoint_lineage, samples_seen_total, stage_summary
from perception.training.log import RunningMeans, append_log, plot_loss_curve, truncate_log

LOG_FILE, CURVE_FILE, SNAPSHOTS = "loss_log.jsonl", "loss_curve.png", "snapshots"


@dataclass
class TrainRun:
    """One training invocation (what a training command parsed)."""

    config: RunConfig
    """The model's whole config; saved as config.json and compared on resume."""
    data: Path
    """Training shard directory."""
    out: Path
    """Checkpoint directory to write."""
    steps: int
    """Total optimisation steps (>= 1)."""
    seed: int = 0
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))
    val_data: Path | None = None
    """Held-out shard directory for validation (None: no validation)."""
    resume: bool = False
    """Continue from out/resume/state.pt (the config must be the same)."""
    progress: bool = True
    command: str = ""
    """The command line, for train.json ("commands" lists every invocation of a resumed run)."""
    max_seconds: float | None = None
    """Wall-clock limit of this invocation (s): the run ends, logged and checkpointed, after the step
    during which it passes; None = no limit."""
    init: Path | None = None
    """Warm start: a checkpoint directory whose model.pt weights initialise every parameter of the
    same name and shape (the rest keep their fresh initialisation); ignored on resume."""


def describe_init(directory: Path) -> str:
    """`directory` as a warm start names it: with the git commit that last changed it when it is
    tracked and unmodified there (a shipped checkpoint changes in place), else with the first 16
    hex digits of its model.pt's SHA-256."""
    directory = Path(directory)
    commit = _clean_commit(directory)
    if commit:
        return f"{directory} at commit {commit}"
    return f"{directory} (model.pt sha256 {weights_digest(directory)})"


def _clean_commit(directory: Path) -> str | None:
    """The short hash of the last commit touching `directory`, when git tracks it unmodified."""
    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(directory), *args, "--", "."], capture_output=True, text=True,
                                  timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None
    commit, changes = git("log", "-1", "--format=%h"), git("status", "--porcelain")
    return commit if commit and changes == "" else None


def warm_start(model: nn.Module, directory: Path) -> dict:
    """Copy the weights of `directory`/model.pt into `model` where name and shape match; returns
    {"from", "loaded", "fresh"} (parameter names) for train.json."""
    state = load_state_dict(directory)
    own = model.state_dict()
    loaded = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
    if not loaded:
        raise CheckpointError(f"{directory}: no weight of its model.pt fits this network")
    model.load_state_dict(loaded, strict=False)
    return {"from": describe_init(directory), "loaded": len(loaded), "fresh": sorted(set(own) - set(loaded))}


@dataclass
class ModelTraining:
    """What one network brings to the loop: everything model-specific."""

    title: str
    """Shown on the loss curve."""
    model: nn.Module
    loss: LossFn
    """(model, batch on device) -> loss terms with 'total' (scalars)."""
    batches: Callable[[int], Iterable[Batch]]
    """epoch -> that epoch's CPU batches, in an order that depends on the epoch alone (not on
    what ran before: no global RNG); it ends with the epoch."""
    samples_per_epoch: int
    curve_terms: tuple[str, ...]
    """Loss terms plotted and shown on the progress bar."""
    info: dict = field(default_factory=dict)
    """Static part of train.json (config name, data spec, ...)."""
    validate: Callable[[nn.Module], dict[str, float]] | None = None
    """model (eval mode, no grad) -> validation figures; None: no validation."""
    before_step: Callable[[int, int], dict[str, float]] | None = None
    """(step, total steps) -> extra figures for the log line, called before each step (warm-ups)."""


def learning_rate(step: int, total_steps: int, train: TrainConfig) -> float:
    """Step decay: lr * gamma^(number of milestones, as fractions of total_steps, already passed)."""
    passed = sum(step >= math.floor(f * total_steps) for f in train.lr_milestones)
    return train.lr * train.lr_gamma ** passed


def _check_resume_config(run: TrainRun) -> None:
    try:
        stored = load_config(run.out, type(run.config))
    except CheckpointError as err:
        raise CheckpointError(f"cannot resume from {run.out}: {err}") from err
    if stored.to_dict() != run.config.to_dict():
        raise CheckpointError(f"cannot resume: {run.out}/config.json differs from the requested config; "
                              "rerun with the same options or choose a new --out")


def _previous_record(out: Path) -> dict:
    previous = out / TRAIN_FILE
    return json.loads(previous.read_text()) if previous.is_file() else {}


def run_training(run: TrainRun, build: Callable[[TrainRun], ModelTraining]) -> dict:
    """Seed torch with `run.seed`, build the model's parts, train for `run.steps` steps (or until
    `run.max_seconds`); returns train.json's record."""
    t, out = run.config.train, Path(run.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(run.seed)
    parts = build(run)
    model = parts.model.to(run.device).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=t.lr)
    step, seen, elapsed_before, commands = 0, 0, 0.0, [run.command]
    per_epoch = max(parts.samples_per_epoch, 1)
    epoch, position = 0, 0
    running, recent = RunningMeans(), deque(maxlen=max(50, t.log_every))
    last_val: dict | None = None
    earlier: list[dict] = []  # the stages before this one (the warm start's lineage)
    if run.resume:
        _check_resume_config(run)
        state = load_resume_state(out)
        if int(state["step"]) >= run.steps and (out / TRAIN_FILE).is_file():
            return _previous_record(out)  # already there: nothing to train, nothing rewritten
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        torch.set_rng_state(state["torch_rng"])
        if "cuda_rng" in state and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state["cuda_rng"])
        step, seen, elapsed_before = int(state["step"]), int(state["samples_seen"]), float(state["elapsed_s"])
        epoch, position = int(state.get("epoch", math.ceil(seen / per_epoch))), int(state.get("position", 0))
        running.sums, running.count = dict(state.get("running_sums", {})), int(state.get("running_count", 0))
        recent.extend(state.get("recent", []))
        last_val = state.get("last_val")
        truncate_log(out / LOG_FILE, step)
        previous = _previous_record(out)
        commands = previous.get("commands", []) + commands
        if previous.get("init"):
            parts.info["init"] = previous["init"]
        earlier = list(previous.get("lineage", [])[:-1])
    else:
        if (out / LOG_FILE).exists():
            (out / LOG_FILE).unlink()
        if run.init is not None:
            parts.info["init"] = warm_start(model, run.init)
            earlier = checkpoint_lineage(run.init)
    batches = islice(iter(parts.batches(epoch)), position, None)  # resumed: past the batches already trained on
    info = {"command": run.command, "commands": commands, **parts.info, "seed": run.seed,
            "device": str(run.device), "threads": torch.get_num_threads(), "torch": torch.__version__,
            "parameters": sum(p.numel() for p in model.parameters()), "total_steps": run.steps}
    stop_reason = "interrupted"
    start = time.perf_counter()

    def checkpoint(finished: bool) -> dict:
        elapsed = elapsed_before + time.perf_counter() - start
        final = {k: sum(r[k] for r in recent) / len(recent) for k in recent[0]} if recent else {}
        record = {**info, "steps": step, "samples_seen": seen, "epochs": seen / per_epoch, "wall_time_s": elapsed,
                  "step_time_s": elapsed / max(step, 1), "final_losses": final, "final_val": last_val,
                  "finished": finished, "stop_reason": "steps" if finished else stop_reason}
        record["lineage"] = earlier + [stage_summary(record, t.batch_size)]
        record["samples_seen_total"] = samples_seen_total(record["lineage"])
        directories = [out]
        if t.snapshot_every and step % t.snapshot_every == 0 and not finished:  # the last one is `out` itself
            directories.append(out / SNAPSHOTS / f"step-{step:06d}")
        for directory in directories:
            save_checkpoint(directory, model, run.config, record)
            generator = (parts.info.get("data") or {}).get("generator")
            if generator and "spp" in generator:  # rendered training data: record what the network saw
                write_render_settings(directory, generator_render_settings(generator),
                                      "from the training data's generator")
        state = {"model": model.state_dict(), "optimizer": optimizer.state_dict(),
                 "torch_rng": torch.get_rng_state(), "step": step, "samples_seen": seen, "elapsed_s": elapsed,
                 "epoch": epoch, "position": position, "running_sums": dict(running.sums),
                 "running_count": running.count, "recent": list(recent), "last_val": last_val}
        if torch.cuda.is_available():
            state["cuda_rng"] = torch.cuda.get_rng_state_all()
        save_resume_state(out, state)
        if (out / LOG_FILE).exists():
            plot_loss_curve(out / LOG_FILE, out / CURVE_FILE, parts.title, parts.curve_terms)
        return record

    bar = tqdm(total=run.steps, initial=step, disable=not run.progress, dynamic_ncols=True, desc="train")
    try:
        while step < run.steps:
            batch = next(batches, None)
            if batch is None:  # the epoch is over
                if position == 0:
                    raise RuntimeError(f"epoch {epoch} of the training data gave no batch; check the data and the filters")
                epoch, position = epoch + 1, 0
                batches = iter(parts.batches(epoch))
                continue
            batch = batch_to(batch, run.device)
            lr = learning_rate(step, run.steps, t)
            for group in optimizer.param_groups:
                group["lr"] = lr
            extra = parts.before_step(step, run.steps) if parts.before_step else {}
            terms = parts.loss(model, batch)
            optimizer.zero_grad(set_to_none=True)
            terms["total"].backward()
            if t.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), t.grad_clip)
            optimizer.step()
            step, position = step + 1, position + 1
            seen += int(next(iter(batch.values())).shape[0])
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
                append_log(out / LOG_FILE, {"kind": "train", "step": step, "lr": lr, **extra, "epoch": seen / per_epoch,
                                            "time_s": elapsed_before + time.perf_counter() - start, **means})
                bar.set_postfix({k: f"{means[k]:.3g}" for k in parts.curve_terms if k in means})
            if parts.validate is not None and (step % t.val_every == 0 or step == run.steps):
                model.eval()
                with torch.no_grad():
                    last_val = parts.validate(model)
                model.train()
                append_log(out / LOG_FILE, {"kind": "val", "step": step, **last_val})
            if out_of_time and step < run.steps:
                stop_reason = "time limit"
                break
            snapshot = bool(t.snapshot_every) and step % t.snapshot_every == 0
            if (step % t.checkpoint_every == 0 or snapshot) and step < run.steps:
                checkpoint(False)
    except KeyboardInterrupt:
        checkpoint(False)
        bar.close()
        raise
    bar.close()
    return checkpoint(step >= run.steps)
