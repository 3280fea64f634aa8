"""The GPU run's driver: checks, set-up, then every stage in a child process with its deadline.

Standard library only (it runs before set-up). Exit codes: 0 all outputs written; 1 a stage failed
or an output is missing (summary.json says which); 2 bad arguments or no CUDA device; 3 set-up failed.
"""
from __future__ import annotations

import argparse
import os
import shutil
import socket
import sys
import time
from dataclasses import asdict
from pathlib import Path

from scripts.gpu_run.budget import STAGES, BudgetConfig, stage_deadlines, toy_budget
from scripts.gpu_run.device import cuda_device_problem
from scripts.gpu_run.install import SetupError, ensure_environment
from scripts.gpu_run.plan import RunPlan, full_plan, toy_plan
from scripts.gpu_run.report import (TIMING_KEYS, Summary, collect_timings, datagen_figures, finish_manifest,
                                    write_json)
from scripts.gpu_run.runner import StageResult, run_stage

REPO = Path(__file__).resolve().parents[2]
WORK_PARTS = ("test_data", "train_data", "train")
"""Subdirectories of the work directory a run owns (cleared at its start)."""
OUT_PARTS = ("stages", "logs", "eval", "checkpoint", "summary.json", "timings.json", "train.json", "loss_curve.png",
             "plan.json")
"""What a run writes into OUT_DIR (cleared at its start, so nothing stale is mixed in)."""
GRACE_S = {"train": 20.0}


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="scripts/gpu_run.sh", description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path, help="OUT_DIR: checkpoint, train.json, loss curve, timings.json, summary.json")
    p.add_argument("--minutes", type=float, default=None,
                   help="wall-clock budget, set-up included (default 12; --toy 10)")
    p.add_argument("--toy", action="store_true", help="the CPU rehearsal: every stage, tiny sizes")
    p.add_argument("--work", type=Path, default=None,
                   help="scratch directory (default: runs/gpu_run_work in the checkout)")
    p.add_argument("--workers", type=int, default=None, help="rendering processes (default: cores - 2)")
    p.add_argument("--python", default=None, help="interpreter for the stages (default: .venv's, else this one)")
    p.add_argument("--wheels", type=Path, default=None, help="install missing packages from this wheel folder only")
    return p.parse_args(argv)


def clear(root: Path, parts: tuple[str, ...]) -> None:
    """Remove the named entries of `root` (only those: the run's own outputs)."""
    for part in parts:
        path = root / part
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()


def missing_prerequisite(name: str, plan: RunPlan) -> str | None:
    """Why stage `name` cannot run (a missing input), or None."""
    needs = {"train": plan.path("train_data", "manifest.json"), "export": plan.path("train", "model.pt"),
             "nocs_eval": plan.out_path("checkpoint", "model.pt"), "pose_eval": plan.out_path("checkpoint", "model.pt"),
             "score": plan.out_path("eval", "pose")}
    path = needs.get(name)
    if path is not None and not path.exists():
        return f"{path} does not exist"
    if name == "nocs_eval" and not plan.path("test_data", "manifest.json").exists():
        return "no test shards"
    return None


def judge(name: str, result: StageResult, datagen: dict | None) -> StageResult:
    """The training shards are meant to be cut at their deadline: that counts as ok when shards were
    kept; so does an unfinished collision stage (the renderers decompose what is left on demand)."""
    if name == "train_data" and result.status == "deadline" and datagen and datagen.get("samples", 0) > 0:
        result.status = "ok"
        result.note = (f"stopped at its deadline as planned; {datagen['scenes']} scenes, "
                       f"{datagen['samples']} samples kept")
    if name == "collision" and result.status == "deadline":
        result.status, result.note = "ok", "stopped at its deadline; the renderers decompose the remaining hulls"
    return result


def print_report(summary: dict, timings: dict) -> None:
    print("\nstage        status    seconds  note")
    for name, s in summary["stages"].items():
        note = (s.get("note") or "").splitlines()
        print(f"{name:12} {s['status']:9} {s.get('seconds', 0):7.1f}  {note[-1][:100] if note else ''}")
    for key in TIMING_KEYS:
        print(f"{key:26} {timings.get(key)}")


def main(argv: list[str] | None = None) -> int:
    started = time.time()
    args = parse_args(argv)
    try:
        minutes = args.minutes if args.minutes is not None else (10.0 if args.toy else 12.0)
        budget = toy_budget(minutes) if args.toy else BudgetConfig(minutes=minutes)
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if not args.toy:
        problem = cuda_device_problem()
        if problem:
            print(f"error: no CUDA device ({problem}); the full run needs an NVIDIA GPU. "
                  "`scripts/gpu_run.sh OUT_DIR --toy` runs the same stages on the CPU.", file=sys.stderr)
            return 2
    out = args.out.resolve()
    work = (args.work or REPO / "runs" / "gpu_run_work").resolve()
    out.mkdir(parents=True, exist_ok=True)
    work.mkdir(parents=True, exist_ok=True)
    clear(out, OUT_PARTS)
    clear(work, WORK_PARTS)
    summary = Summary(out, started, {"mode": "toy" if args.toy else "full", "minutes": budget.minutes,
                                     "command": " ".join(["scripts/gpu_run.sh", *(argv or sys.argv[1:])]),
                                     "host": socket.gethostname(), "cores": os.cpu_count(), "work": str(work)})
    try:
        environment = ensure_environment(REPO, work / "site", started + budget.setup_deadline_s, args.python,
                                         args.wheels)
    except SetupError as err:
        summary.stage("setup", {"status": "failed", "seconds": time.time() - started, "note": str(err)})
        print(f"error: set-up failed: {err}", file=sys.stderr)
        return 3
    summary.stage("setup", {"status": "ok", "seconds": environment.seconds, **environment.report()})
    torch_info = environment.torch
    if not args.toy and not torch_info.get("cuda_available"):
        note = (f"no CUDA device usable by torch {torch_info.get('torch')} "
                f"(CUDA build: {torch_info.get('cuda_build')}): torch.cuda.is_available() is False")
        summary.stage("cuda", {"status": "failed", "seconds": 0.0, "note": note})
        print(f"error: {note}. Install a CUDA build of torch, or run --toy.", file=sys.stderr)
        return 2
    env = environment.env
    env.setdefault("TGRASP_CACHE_DIR", str(REPO / ".cache" / "gpu_run"))
    env.setdefault("MPLBACKEND", "Agg")
    cores = os.cpu_count() or 1
    plan = toy_plan(str(out), str(work)) if args.toy else full_plan(str(out), str(work), cores, args.workers)
    (out / "plan.json").write_text(plan.to_json())
    try:
        deadlines = stage_deadlines(budget, time.time() - started)
    except ValueError as err:  # set-up took the whole budget
        summary.stage("plan", {"status": "failed", "seconds": 0.0, "note": str(err)})
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"python {environment.python_version} ({environment.python}), torch {torch_info.get('torch')}, "
          f"device {torch_info.get('device_name', plan.device)}; installed: {environment.installed or 'nothing'}",
          flush=True)
    summary.update(plan=asdict(plan), deadlines_s=deadlines, python=environment.python)
    datagen: dict[str, dict] = {}
    for name in STAGES:
        why = missing_prerequisite(name, plan)
        if why:
            summary.stage(name, StageResult(name, "skipped", 0.0, note=why).to_dict())
            continue
        deadline = started + deadlines[name]
        argv_stage = [environment.python, "-m", "scripts.gpu_run.stage", name, "--plan", str(out / "plan.json"),
                      "--deadline", f"{deadline:.3f}"]
        print(f"[{time.time() - started:6.0f} s] stage {name} (deadline {deadlines[name]:.0f} s)", flush=True)
        result = run_stage(name, argv_stage, deadline, out / "logs" / f"{name}.log", env=env, cwd=REPO,
                           grace_s=GRACE_S.get(name, 5.0))
        if name in ("test_data", "train_data"):
            datagen[name] = datagen_figures(finish_manifest(plan.path(name)), result.seconds)
        result = judge(name, result, datagen.get(name))
        summary.stage(name, result.to_dict())
        write_json(out / "timings.json", collect_timings(out, torch_info, datagen))
    timings = collect_timings(out, torch_info, datagen)
    write_json(out / "timings.json", timings)
    ok = (all(s["status"] == "ok" for s in summary.data["stages"].values())
          and all(timings.get(k) is not None for k in TIMING_KEYS) and (out / "checkpoint" / "model.pt").is_file())
    summary.update(ok=ok)
    print_report(summary.data, timings)
    print(f"{'all stages ok' if ok else 'INCOMPLETE: see summary.json'}; outputs in {out} "
          f"({time.time() - started:.0f} s)")
    return 0 if ok else 1
