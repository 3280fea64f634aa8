"""Train the ablation's variants, two runs at a time, each resumable, each handed on when done.

A variant's run lives under the cache dir (`run_dir`: checkpoint, resume state) while it trains;
when it has finished, its train.json, config.json, loss log and curve are copied to
`OUT/<variant>/` (committed; the weights are not) and `train_each` hands the run to its caller
(the evaluation) while the other runs go on. A finished run in the cache is not trained again;
a partial one resumes. Every run trains on the budget's `categories` (`data.categories`).
"""
from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from common.atomic import atomic_write_text
from common.children import Children
from assets.cache import cache_dir
from perception.stereopose.config import check_categories
from perception.stereopose.shards import read_manifest
from studies.ablation.variants import Variant

KEPT_FILES = ("train.json", "config.json", "loss_log.jsonl", "loss_curve.png", "render_settings.json")
"""What `OUT/<variant>/` keeps of a finished run."""


@dataclass(frozen=True)
class Budget:
    """The same for every variant: data, steps x batch, schedule (the preset's), threads, categories."""

    data: str
    val_data: str | None = None
    config: str = "cpu"
    steps: int = 1500
    batch_size: int = 16
    threads: int = 1
    categories: tuple[str, ...] = ("mug",)
    """The training samples' categories (`data.categories`; empty: every sample of the shards)."""
    overrides: tuple[str, ...] = field(default_factory=tuple)
    """Extra `section.field=value` overrides applied to every variant alike (after `categories`)."""

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1 or self.threads < 1:
            raise ValueError(f"steps, batch size and threads must be >= 1, got {self.steps}, {self.batch_size}, "
                             f"{self.threads}")
        check_categories(tuple(self.categories))

    def key(self) -> str:
        """A short hash of the budget naming its runs (under the cache dir) and its kept evaluations;
        the data enter by `data_identity`, not by path, so the key is the same on another machine."""
        fields = {**asdict(self), "data": data_identity(self.data),
                  "val_data": data_identity(self.val_data) if self.val_data else None}
        return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


def data_identity(root: str) -> dict:
    """What names a shard directory on any machine: its folder name, format, split, crop size,
    categories, shard and sample counts (from its manifest.json; the shards may lie elsewhere)."""
    manifest = read_manifest(root)
    return {"name": Path(root).expanduser().absolute().name, "split": manifest.split, "crop_size": manifest.crop_size,
            "categories": list(manifest.categories), "shards": len(manifest.shards), "samples": manifest.samples}


def run_dir(budget: Budget, variant: Variant) -> Path:
    return cache_dir("ablation", budget.key()) / variant.name


def command(budget: Budget, variant: Variant, out: Path, resume: bool) -> list[str]:
    """The training command of one variant (the project's one StereoPose training command)."""
    cmd = [sys.executable, "-m", "perception.stereopose.train", "--config", budget.config, "--data", budget.data,
           "--out", str(out), "--steps", str(budget.steps), "--batch-size", str(budget.batch_size),
           "--seed", str(variant.seed), "--threads", str(budget.threads), "--no-progress", *variant.flags]
    if budget.val_data:
        cmd += ["--val-data", budget.val_data]
    if budget.categories:
        cmd += ["--set", f"data.categories={json.dumps(list(budget.categories))}"]
    for item in budget.overrides:
        cmd += ["--set", item]
    return cmd + (["--resume"] if resume else [])


def is_finished(directory: Path) -> bool:
    path = directory / "train.json"
    try:
        return bool(json.loads(path.read_text()).get("finished"))
    except (OSError, ValueError):
        return False


def train_variant(budget: Budget, variant: Variant, out: Path, log: Path, children: Children | None = None) -> Path:
    """Train (or resume) one variant, its training process one of `children`; copy its records to
    `out/<variant>/`; returns the run dir."""
    run = run_dir(budget, variant)
    if not is_finished(run):
        resume = (run / "resume" / "state.pt").exists()
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a") as stream:
            code = (children or Children()).run(command(budget, variant, run, resume), stdout=stream,
                                                stderr=subprocess.STDOUT)
        if code != 0 or not is_finished(run):
            raise RuntimeError(f"ablation variant {variant.name} did not finish (exit {code}); see {log}")
    kept = out / variant.name
    kept.mkdir(parents=True, exist_ok=True)
    for name in KEPT_FILES:
        if (run / name).exists():
            shutil.copyfile(run / name, kept / name)
    atomic_write_text(kept / "budget.json", json.dumps({**asdict(budget), "variant": variant.name,
                                                        "switches": variant.switches, "run_dir": str(run)}, indent=1))
    return run


def train_each(budget: Budget, variants: list[Variant], out: Path, parallel: int,
               then: Callable[[Variant, Path], None]) -> list[str]:
    """Train (or resume) every variant, `parallel` at a time; as each finishes, call
    then(variant, run dir) in this thread (one call at a time) while the others go on training.
    Returns one line per variant whose training or `then` failed; the others are done. Stopped
    (Ctrl-C, SIGTERM), it stops the training processes and starts no more (they resume later)."""
    failures: list[str] = []
    if not variants:
        return failures
    print(f"ablation: training {len(variants)} variants ({', '.join(v.name for v in variants)}), {parallel} at a "
          f"time, {budget.steps} steps x {budget.batch_size}", flush=True)
    children = Children()
    with ThreadPoolExecutor(max_workers=max(1, parallel)) as pool, children.stopped_on_exit():
        futures = {pool.submit(train_variant, budget, v, out, out / "logs" / f"{v.name}.log", children): v
                   for v in variants}
        for future in as_completed(futures):
            variant = futures[future]
            try:
                run = future.result()
                print(f"ablation: {variant.name} trained", flush=True)
                then(variant, run)
            except Exception as err:  # noqa: BLE001  (reported; the other variants go on)
                failures.append(f"{variant.name}: {type(err).__name__}: {err}")
                print(f"ablation: {failures[-1]}", flush=True)
    return failures
