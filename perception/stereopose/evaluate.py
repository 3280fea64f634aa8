"""StereoPose pose accuracy on test-split scenes (novel instances) of the paper's category splits.

    python -m perception.stereopose.evaluate --splits bottle bottle_cup mug --objects 200 --out DIR \
        [--estimators stereopose stereopose_umeyama stereopose_noback oracle_5mm_5deg] [--workers N]
        [--checkpoint DIR] [--seed 0] [--image-size 640 480] [--spp N] [--device auto] [--threads T]
        [--points M] [--solver FIELD=VALUE ...] [--sensor none|active_stereo|heuristic]

Per split (bottle; bottle + cup; mug) test scenes are rendered with the env (the split's
categories; stereo RGB only unless --sensor adds the simulated depth the RGB-D baselines need,
e.g. `--sensor active_stereo --estimators stereopose spd_raw spd_completed spd_gtdepth keypose`)
and every listed estimator runs on the same observation. One DESIGN §8 record per estimator and
ground-truth object seen by at least `--min-pixels` first-hit pixels in both views (pred null on a
miss, with the reason in `error`), latency per object, plus `network_s` / `solver_s` for
StereoPose. Scenes are taken in order (seed = f(--seed, index), as in eval.benchmark) until the
split has >= --objects objects; the count does not depend on --workers. Records are committed
per scene (DIR/SPLIT/records.jsonl + done.txt), so a rerun resumes. Then `eval.score` writes
DIR/SPLIT/{metrics.json, table.md, curves}, and DIR/summary.json + summary.md hold the headline
columns and the network / solver timings.

Estimator names: stereopose[_umeyama][_noback] (this package, --checkpoint), oracle or
oracle_<mm>mm_<deg>deg (ground truth plus exact-size noise), or any `make_estimator` spec.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import re
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

SPLITS = {"bottle": ("bottle",), "bottle_cup": ("bottle", "cup"), "mug": ("mug",)}
DEFAULT_ESTIMATORS = ("stereopose", "stereopose_umeyama", "stereopose_noback", "oracle_5mm_5deg")
HEADLINE = ("3D25", "3D50", "10deg5cm", "10deg10cm", "rot_err_deg", "trans_err_cm", "n_gt", "n_pred")


@dataclass(frozen=True)
class EvalSettings:
    """What one evaluation run renders and whom it asks (identical for every worker)."""

    estimators: tuple[str, ...] = DEFAULT_ESTIMATORS
    checkpoint: str | None = None
    """StereoPose checkpoint directory (None: the shipped one)."""
    device: str = "auto"
    image_size: tuple[int, int] = (640, 480)
    spp: int | None = None
    """Samples per pixel (None: the env's default)."""
    seed: int = 0
    sensor: str = "none"
    """The env's depth_sensor: "none" (stereo RGB only), "active_stereo" or "heuristic"."""
    min_pixels: int = 100
    """An object counts when it has this many first-hit pixels in each view (as eval.benchmark)."""
    stereopose: tuple[tuple[str, object], ...] = ()
    """Extra StereoPoseEstimator keyword arguments, e.g. (("n_points", 512), ("solver", {...}))."""

    def stereopose_kwargs(self) -> dict:
        return dict(self.stereopose)


def build_estimator(name: str, checkpoint: str | None = None, device: str = "auto", stereopose: dict | None = None):
    """The estimator called `name` (see the module docstring); `stereopose` holds extra
    StereoPoseEstimator keyword arguments."""
    from perception.registry import make_estimator
    from perception.stereopose.estimator import StereoPoseEstimator

    variant = re.fullmatch(r"stereopose(_umeyama)?(_noback)?", name)
    if variant:
        return StereoPoseEstimator(checkpoint, device=device, mode="umeyama" if variant[1] else "decoupled",
                                   use_back=not variant[2], **(stereopose or {}))
    return make_estimator(name)


def benchmark_config(settings: EvalSettings, split: str, scenes: int = 1):
    """The eval.benchmark configuration describing this split's run (scene ids, seeds, resume key)."""
    from eval.bench_config import BenchmarkConfig

    kwargs = {"estimators": settings.estimators,
              "estimator_kwargs": {"checkpoint": settings.checkpoint, **settings.stereopose_kwargs()},
              "split": "test", "categories": SPLITS[split], "scenes": scenes, "seed": settings.seed,
              "image_size": tuple(settings.image_size), "depth_sensor": settings.sensor,
              "min_visible_pixels": settings.min_pixels, "grasp": False, "qualitative": 0}
    if settings.spp is not None:
        kwargs["spp"] = settings.spp
    return BenchmarkConfig(**kwargs)


class SceneEvaluator:
    """One env (the split's categories) and every estimator; runs scene `index` into records."""

    def __init__(self, settings: EvalSettings, split: str):
        from envs.transparent_grasp_env import TransparentGraspEnv

        self.config = benchmark_config(settings, split)
        extra = settings.stereopose_kwargs()
        self.estimators = [build_estimator(n, settings.checkpoint, settings.device, stereopose=extra)
                           for n in settings.estimators]
        privileged = any(e.uses_ground_truth for e in self.estimators)  # e.g. spd_gtdepth reads the true depth
        self.env = TransparentGraspEnv(**self.config.env_kwargs(ground_truth_maps=privileged))

    def run(self, index: int) -> tuple[str, list[dict], int]:
        """(scene id, records, number of evaluated objects)."""
        from eval.bench_config import scene_id, scene_seed
        from eval.records import make_record
        from perception import Observation

        name, seed = scene_id(self.config, index), scene_seed(self.config, index)
        obs_dict, info = self.env.reset(seed=seed)
        obs = Observation.from_dict(obs_dict)
        right = dict(zip(*np.unique(obs.instance_mask_right, return_counts=True)))
        evaluated = [o for o in info["objects"] if o["pixels"] >= self.config.min_visible_pixels
                     and right.get(o["slot"], 0) >= self.config.min_visible_pixels]
        records = []
        for spec, estimator in zip(self.config.estimators, self.estimators):
            estimates, errors, times = self._estimate(estimator, obs, info)
            for o in evaluated:
                e = estimates.get(o["slot"])
                gt = {"R": o["R"], "t": o["t"], "extents": o["extents"], "handle_visible": bool(o["handle_visible"])}
                pred = None if e is None else {"R": e.R, "t": e.t, "extents": e.extents, "score": e.score}
                extra = {"error": errors[o["slot"]]} if e is None else {}
                timing = times(o["slot"])
                records.append(make_record(name, estimator.name, o["category"], o["slot"], gt, pred, None,
                                           timing.pop("latency_s"), instance=o["instance"],
                                           visible_fraction=o["visible_fraction"], **extra, **timing))
        return name, records, len(evaluated)

    def _estimate(self, estimator, obs, info):
        """(valid estimates by slot, reasons by slot, slot -> {latency_s[, network_s, solver_s]})."""
        start = time.perf_counter()
        crash = None
        try:
            raw = estimator.estimate(obs, ground_truth=info) if estimator.uses_ground_truth else estimator.estimate(obs)
        except Exception as err:  # a crashing estimator is a recorded miss, not a crashed run
            traceback.print_exc(limit=2)
            raw, crash = [], f"{type(err).__name__}: {err}"
        share = (time.perf_counter() - start) / max(len(obs.slots()), 1)
        valid, errors = {}, {}
        for e in raw:
            problems = e.problems()
            if problems:
                errors[e.slot] = "invalid estimate: " + "; ".join(problems)
            else:
                valid[e.slot] = e
        failures = {} if crash else dict(getattr(estimator, "last_failures", {}) or {})
        for slot, _ in obs.slots():
            if slot not in valid:
                errors.setdefault(slot, crash or failures.get(slot, "no estimate"))
        report = {} if crash else (getattr(estimator, "last_report", None) or {})

        def times(slot: int) -> dict:  # StereoPose: its network share + this object's solve
            if "network_s_per_object" not in report:
                return {"latency_s": share}
            network, solver = report["network_s_per_object"], report["solver_s"].get(slot, 0.0)
            return {"latency_s": network + solver, "network_s": network, "solver_s": solver}
        return valid, errors, times


_worker: SceneEvaluator | None = None


def _init(settings: EvalSettings, split: str, threads: int) -> None:
    global _worker
    import drjit
    import torch

    drjit.set_thread_count(threads)
    torch.set_num_threads(threads)
    _worker = SceneEvaluator(settings, split)


def _run(index: int):
    return _worker.run(index)


def evaluate_split(settings: EvalSettings, split: str, objects: int, out: Path, workers: int = 1,
                   threads: int | None = None, max_scenes: int = 100000) -> Path:
    """Render scenes of `split` in order until >= `objects` objects are recorded; returns records.jsonl."""
    from eval.bench_config import scene_id
    from eval.bench_store import RecordStore
    from eval.records import read_records

    store_config = benchmark_config(settings, split)
    store = RecordStore(out / split, store_config)
    done = read_records(store.records_path) if store.records_path.exists() else []
    counted = len({(r["scene"], r["object"]) for r in done if r["gt"] is not None})
    threads = threads or max(1, (os.cpu_count() or 1) // max(workers, 1))
    bar = tqdm(total=objects, initial=min(counted, objects), desc=f"evaluate {split}", unit="object")
    pool = (mp.get_context("spawn").Pool(workers, initializer=_init, initargs=(settings, split, threads))
            if workers > 1 else None)
    if pool is None:
        _init(settings, split, threads)
    try:
        index = 0
        while counted < objects and index < max_scenes:
            batch = []
            while len(batch) < max(2 * workers, 1) and index < max_scenes:
                if scene_id(store_config, index) not in store.done:
                    batch.append(index)
                index += 1
            for scene, records, n in (pool.imap(_run, batch) if pool else map(_run, batch)):
                if counted >= objects:
                    break  # later scenes of the batch are dropped: the result does not depend on --workers
                store.add(scene, records)
                counted += n
                bar.update(min(n, objects - bar.n))
    finally:
        bar.close()
        if pool is not None:
            pool.terminate()
    return store.records_path


def timing_summary(records: list[dict]) -> dict:
    """Per estimator: objects, mean latency, network and solver ms per object (where recorded)."""
    out = {}
    for name in sorted({r["estimator"] for r in records}):
        rows = [r for r in records if r["estimator"] == name and r["gt"] is not None]
        entry = {"objects": len(rows), "misses": sum(r["pred"] is None for r in rows)}
        for key in ("latency_s", "network_s", "solver_s"):
            values = [r[key] for r in rows if r.get(key) is not None]
            if values:
                entry[key.replace("_s", "_ms_per_object")] = 1000 * float(np.mean(values))
        reasons: dict[str, int] = {}
        for r in rows:
            if r["pred"] is None:
                key = str(r.get("error", "no estimate")).split(":")[0]
                reasons[key] = reasons.get(key, 0) + 1
        entry["miss_reasons"] = reasons
        out[name] = entry
    return out


def summarize(out: Path, splits: list[str]) -> dict:
    """Score every split with eval.score (tables and curves per split) and write summary.json/.md."""
    from eval.records import read_records
    from eval.score import score, write_outputs

    summary: dict = {"splits": {}, "timings": {}}
    lines = ["| split | estimator | " + " | ".join(HEADLINE) + " | network ms/obj | solver ms/obj |",
             "|" + "---|" * (len(HEADLINE) + 4)]
    for split in splits:
        records = read_records(out / split / "records.jsonl")
        scores = score(records)
        write_outputs(scores, out / split)
        rows = scores.metrics["splits"].get(split, {})
        times = timing_summary(records)
        summary["splits"][split], summary["timings"][split] = rows, times
        for name, row in rows.items():
            cells = [_fmt(row.get(c)) for c in HEADLINE]
            t = times.get(name, {})
            cells += [_fmt(t.get("network_ms_per_object")), _fmt(t.get("solver_ms_per_object"))]
            lines.append(f"| {split} | {name} | " + " | ".join(cells) + " |")
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    (out / "summary.md").write_text("# Pose evaluation (test split, novel instances)\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))
    return summary


def _json_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _fmt(v) -> str:
    return "-" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m perception.stereopose.evaluate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--splits", nargs="+", default=list(SPLITS), choices=list(SPLITS))
    parser.add_argument("--objects", type=int, default=200, help="objects per split (at least)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--estimators", nargs="+", default=list(DEFAULT_ESTIMATORS))
    parser.add_argument("--checkpoint", default=None, help="StereoPose checkpoint (default: the shipped one)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--threads", type=int, default=None, help="torch/drjit threads per worker")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=None)
    parser.add_argument("--min-pixels", type=int, default=EvalSettings.min_pixels)
    parser.add_argument("--sensor", default="none", choices=("none", "active_stereo", "heuristic"),
                        help="depth sensor (the RGB-D baselines need one)")
    parser.add_argument("--device", default="auto")
    parser.add_argument("--points", type=int, default=None, help="StereoPose pixels per view (default: the config's M)")
    parser.add_argument("--solver", action="append", default=[], metavar="FIELD=VALUE",
                        help="StereoPose SolverConfig override (JSON value), e.g. match_max_nocs=0.1")
    args = parser.parse_args(argv)
    if args.objects < 1:
        parser.error("--objects must be >= 1")
    extra: dict = {"n_points": args.points} if args.points else {}
    if args.solver:
        extra["solver"] = {k: _json_value(v) for k, _, v in (item.partition("=") for item in args.solver)}
    settings = EvalSettings(tuple(args.estimators), args.checkpoint, args.device, tuple(args.image_size), args.spp,
                            args.seed, args.sensor, args.min_pixels, tuple(sorted(extra.items())))
    names = [build_estimator(n, settings.checkpoint, "cpu", stereopose=extra).name for n in settings.estimators]
    if len(set(names)) != len(names):
        parser.error(f"--estimators give duplicate estimator names {names}")
    start = time.perf_counter()
    for split in args.splits:
        evaluate_split(settings, split, args.objects, args.out, args.workers, args.threads)
    summary = summarize(args.out, args.splits)
    print(f"wrote {args.out}/summary.json, summary.md and per-split tables ({time.perf_counter() - start:.0f} s)")
    return summary


if __name__ == "__main__":
    main()
