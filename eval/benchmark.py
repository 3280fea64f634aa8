"""The benchmark: every estimator on identical observations, pose and grasp tables, plots.

    python -m eval.benchmark --estimators stereopose spd_completed keypose oracle \
        --split test --scenes 20 --out out/bench [--workers 2] [--ray [ADDRESS]] [--mode clear]
    python -m eval.benchmark --splits bottle bottle_cup mug --objects 200 --no-grasp \
        --estimators stereopose keypose --out out/pose      # Table I: OUT/<split>/, OUT/summary.md

Per scene: one reset and one render; every estimator estimates on that same observation; for
every object each estimator's best planned grasp is tried from the same saved physics state.
Records (docs/design.md §records) are committed per scene, so an interrupted run (even `kill -9`) resumes with
nothing lost or duplicated. At the end `eval.score` writes metrics.json, table.md and AP curves,
and this command adds a grasp-success bar chart, qualitative sheets and timings.json (ms per object,
and the network / solver split where an estimator reports it). With `--objects N` scenes are taken
in order until N objects are evaluated (the last scene whole), whatever the number of workers;
`--splits` does that per category split. `--mode clear` runs the env's own table-clearing
episodes instead and reports success rate and percent cleared. `--masks learned` gives every
estimator the trained segmenter's masks and categories instead of the renderer's, each detection
matched to its object by mask IoU (docs/benchmark.md §masks).
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

from assets.warm_cache import instances, warm
from common.atomic import atomic_write_text
from envs.env_arguments import MASK_SOURCES
from envs.mitsuba_scene import DENOISE_QUALITIES
from envs.segmenter.checkpoint import load_segmenter_net
from envs.segmenter.segmenter import DEFAULT_CHECKPOINT
from eval.bench.config import DEFAULT_ESTIMATORS, BenchmarkConfig, scene_count, scene_id
from eval.bench.scene import make_estimators
from eval.bench.store import RecordStore
from eval.bench.workers import SceneCrash, run_local, run_ray
from eval.records import read_records
from eval.render_check import render_setting_warnings, run_render_settings
from eval.reports import grasp_bar_chart, qualitative_sheet
from eval.score import PROTOCOLS, SPLITS, score, write_outputs
from eval.tables import report
from eval.timings import timing_summary, timing_table
from perception import CheckpointError, list_estimators

DATASET_FRAMES = 1_000_000
"""--dataset without --scenes takes every frame (at most this many)."""
HEADLINE = ("3D25", "3D50", "10deg5cm", "10deg10cm", "recall_10deg5cm", "rot_err_deg", "trans_err_cm", "n_gt",
            "n_pred")
"""Columns of the per-split summary (the paper's Table I, then mean errors and counts)."""


def parse_kwargs(items: list[str]) -> dict:
    """--estimator-arg SPEC.KEY=VALUE (VALUE parsed as JSON when it can be) -> {SPEC: {KEY: VALUE}}."""
    out: dict = {}
    for item in items:
        target, _, value = item.partition("=")
        spec, _, key = target.rpartition(".")
        if not spec or not key or not _:
            raise ValueError(f"--estimator-arg {item!r} is not SPEC.KEY=VALUE")
        try:
            parsed = json.loads(value)
        except json.JSONDecodeError:
            parsed = value
        out.setdefault(spec, {})[key] = parsed
    return out


def check_estimators(config: BenchmarkConfig) -> None:
    """Fail fast, before any rendering, on an unknown estimator, bad arguments, a missing or
    corrupt checkpoint (the segmenter's too, with learned masks), or two estimators with one name;
    warn (stderr, one line per estimator) when a checkpoint was trained on other render settings
    than the run's."""
    if config.masks == "learned":
        load_segmenter_net(DEFAULT_CHECKPOINT)
    for line in render_setting_warnings(make_estimators(config), run_render_settings(config)):
        print(line, file=sys.stderr)


def run(config: BenchmarkConfig, out: Path, workers: int = 1, ray_address: str | None = None,
        use_ray: bool = False, progress: bool = True) -> Path:
    """Run (or resume) the pose-and-grasp benchmark into `out`; returns the records path.

    Scenes come back in index order whatever the backend; with `config.objects` the run stops
    after the scene that brings the evaluated objects to that count, so the set of scenes does
    not depend on the number of workers."""
    store = RecordStore(out, config)
    target = config.objects
    counted = store.evaluated_objects() if target else 0
    pending = [] if target and counted >= target else \
        [i for i in range(scene_count(config)) if scene_id(config, i) not in store.done]
    if pending and config.dataset is None:  # the hulls the scenes' physics needs, once per machine
        warmed = warm(instances(config.categories, config.split), workers=max(1, workers), progress=progress)
        if warmed.built and progress:
            print(warmed.line(), file=sys.stderr)
    results = run_ray(config, pending, ray_address, workers) if use_ray else run_local(config, pending, workers)
    sheets = out / "qualitative"
    total = scene_count(config)
    bar = tqdm(total=target or total, initial=min(counted, target) if target else total - len(pending),
               desc=f"benchmark {out.name}", unit="object" if target else "scene", disable=not progress)
    try:
        for result in results:
            store.add(result.scene, result.records)
            if result.qualitative is not None:
                sheets.mkdir(exist_ok=True)
                qualitative_sheet(result.qualitative, sheets / f"{result.scene.replace('/', '_')}.png")
            if not target:
                bar.update(1)
                continue
            bar.update(min(result.evaluated, target - counted))
            counted += result.evaluated
            if counted >= target:
                break
    finally:
        results.close()  # stops the workers: scenes past the target are not recorded
        bar.close()
        store.close()
    if target and counted < target:
        print(f"warning: {out} has {counted} of the {target} objects asked for after {config.scenes} scenes "
              "(raise --scenes)", file=sys.stderr)
    return store.records_path


def run_splits(config: BenchmarkConfig, splits: list[str], out: Path, **kwargs) -> dict[str, Path]:
    """`run` once per category split (the paper's Table I splits), each into `out/<split>`."""
    return {split: run(dataclasses.replace(config, categories=SPLITS[split]), out / split, **kwargs)
            for split in splits}


def reported_scenes(config: BenchmarkConfig, records: list[dict]) -> set[str]:
    """The scenes this run asked for: `config.scenes` of them, or with `config.objects` the scenes
    in order up to the one that brings the evaluated objects to that count."""
    if not config.objects:
        return {scene_id(config, i) for i in range(scene_count(config))}
    objects: dict[str, set] = {}
    for r in records:
        if r["gt"] is not None:
            objects.setdefault(str(r["scene"]), set()).add(r["object"])
    chosen, counted = set(), 0
    for scene in sorted(objects):
        if counted >= config.objects:
            break
        chosen.add(scene)
        counted += len(objects[scene])
    return chosen


def summarize(records_path: Path, out: Path, config: BenchmarkConfig | None = None,
              protocol: str = PROTOCOLS[0]) -> str:
    """Score the records (only the scenes `config` asked for, when given: `reported_scenes`) under
    `protocol` (`eval.score`), write the tables, plots and timings.json, return the printed report
    (AP table, then latency table)."""
    records = read_records(records_path)
    if config is not None:
        scenes = reported_scenes(config, records)
        records = [r for r in records if r["scene"] in scenes]
    scores = score(records, protocol=protocol)
    write_outputs(scores, out)
    grasp_bar_chart(records, out / "grasp_success.png")
    timings = timing_summary(records)
    atomic_write_text(out / "timings.json", json.dumps(timings, indent=1) + "\n")
    return report(scores.metrics) + "\n\nLatency per object\n" + timing_table(timings)


def summarize_splits(config: BenchmarkConfig, records: dict[str, Path], out: Path, protocol: str) -> str:
    """`summarize` each split into `out/<split>`, then out/summary.json and summary.md (both naming
    the protocol and the mask source): the Table I columns of each split (from its own split row,
    with the 95 % intervals that resample instances and scenes where metrics has them) beside the
    network / solver timings."""
    summary: dict = {"protocol": protocol, "masks": config.masks, "splits": {}, "timings": {}}
    lines = ["| split | estimator | " + " | ".join(HEADLINE) + " | ms/obj | network ms/obj | solver ms/obj |",
             "|" + "---|" * (len(HEADLINE) + 5)]
    for split, path in records.items():
        split_config = dataclasses.replace(config, categories=SPLITS[split])
        summarize(path, out / split, split_config, protocol)
        metrics = json.loads((out / split / "metrics.json").read_text())["splits"].get(split, {})
        timings = json.loads((out / split / "timings.json").read_text())
        summary["splits"][split], summary["timings"][split] = metrics, timings
        for name, row in metrics.items():
            t = timings.get(name, {})
            cells = [_cell(row.get(c), row.get("ci95", {}).get(c)) for c in HEADLINE] + [_cell(t.get(k)) for k in
                                                             ("latency_ms_per_object", "network_ms_per_object",
                                                              "solver_ms_per_object")]
            lines.append(f"| {split} | {name} | " + " | ".join(cells) + " |")
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")
    table = "\n".join(lines)
    atomic_write_text(out / "summary.md", f"# Pose and grasp per category split (protocol {protocol}, "
                                          f"{config.masks} masks)\n\n{table}\n")
    return table


def scenes_done(out: Path) -> int:
    """Committed scenes in `out` (and in its per-split directories)."""
    return sum(len(path.read_text().split()) for path in [out / "done.txt", *out.glob("*/done.txt")] if path.is_file())


def _cell(value, interval: dict | None = None) -> str:
    """A summary cell: '38.6', or with its 95 % interval (metrics' `ci95`) '38.6 [30.1, 47.0]'."""
    if value is None:
        return "-"
    text = f"{value:.1f}" if isinstance(value, float) else str(value)
    return text if not interval else f"{text} [{interval['low']:.1f}, {interval['high']:.1f}]"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.benchmark", description=__doc__.split("\n\n")[0])
    parser.add_argument("--estimators", nargs="+", default=list(DEFAULT_ESTIMATORS),
                        help=f"known: {', '.join(list_estimators())}, or package.module:factory")
    parser.add_argument("--estimator-arg", action="append", default=[], metavar="SPEC.KEY=VALUE")
    parser.add_argument("--split", default="test", choices=("train", "test"), help="instance split")
    parser.add_argument("--categories", nargs="+", default=None)
    parser.add_argument("--splits", nargs="+", default=None, choices=[s for s in SPLITS if s != "all"],
                        help="the paper's category splits, each run into OUT/<split> (instead of --categories)")
    parser.add_argument("--scenes", type=int, default=None,
                        help="scenes to run (default 20; with --objects, the most scenes to try, default 10000)")
    parser.add_argument("--objects", type=int, default=None, metavar="N",
                        help="stop once N objects (per split) are evaluated")
    parser.add_argument("--num-objects", type=int, nargs=2, default=(1, 4), metavar=("MIN", "MAX"),
                        help="objects per scene")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=None)
    parser.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=BenchmarkConfig.denoise,
                        help="denoise the RGB views (OIDN); --no-denoise renders as the shipped checkpoints were trained")
    parser.add_argument("--denoise-quality", default=BenchmarkConfig.denoise_quality, choices=DENOISE_QUALITIES,
                        help="OIDN's mode; 'fast' halves the denoiser's time (the checkpoints saw 'high')")
    parser.add_argument("--sensor", default="active_stereo", choices=("active_stereo", "heuristic", "none"))
    parser.add_argument("--masks", default=BenchmarkConfig.masks, choices=MASK_SOURCES,
                        help="the estimators' masks and categories: gt (the renderer's) or learned (the trained "
                             "segmenter's, matched to the objects by mask IoU >= 0.5)")
    parser.add_argument("--min-pixels", type=int, default=BenchmarkConfig.min_visible_pixels,
                        help="objects with fewer visible pixels in either view are not evaluated")
    parser.add_argument("--no-grasp", action="store_true", help="pose only, no grasp trials")
    parser.add_argument("--dataset", default=None, metavar="tod:PATH",
                        help="score the frames of a TOD-layout dataset (pose only; docs/tod.md) instead of rendered scenes")
    parser.add_argument("--qualitative", type=int, default=3, help="scenes with qualitative sheets")
    parser.add_argument("--mode", default="trials", choices=("trials", "clear"))
    parser.add_argument("--estimate-timeout", type=float, default=BenchmarkConfig.estimate_timeout_s, metavar="S",
                        help="an estimate call longer than S seconds is a recorded miss (0: no limit)")
    parser.add_argument("--protocol", default=PROTOCOLS[0], choices=PROTOCOLS,
                        help="scoring protocol (eval.score): all (default) or nocs (the NOCS evaluation code's)")
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                        help="run scenes as Ray tasks (a local instance without ADDRESS)")
    args = parser.parse_args(argv)
    try:
        if args.splits and args.categories:
            raise ValueError("give --splits or --categories, not both")
        if args.splits and args.mode == "clear":
            raise ValueError("--splits runs pose-and-grasp trials; --mode clear takes --categories")
        if args.dataset and args.mode == "clear":
            raise ValueError("--dataset is pose only; --mode clear needs the simulator")
        scenes = args.scenes if args.scenes is not None else (10000 if args.objects else 20)
        fields = dict(estimators=tuple(args.estimators), estimator_kwargs=parse_kwargs(args.estimator_arg),
                      split=args.split, scenes=scenes, objects=args.objects, seed=args.seed,
                      num_objects=tuple(args.num_objects), image_size=tuple(args.image_size),
                      depth_sensor=args.sensor, grasp=not args.no_grasp, min_visible_pixels=args.min_pixels,
                      qualitative=args.qualitative, estimate_timeout_s=args.estimate_timeout or None,
                      denoise=args.denoise, denoise_quality=args.denoise_quality, masks=args.masks)
        if args.categories:
            fields["categories"] = tuple(args.categories)
        if args.spp is not None:
            fields["spp"] = args.spp
        if args.dataset:  # pose only; every frame unless --scenes caps them
            fields.update(dataset=args.dataset, grasp=False, scenes=args.scenes or DATASET_FRAMES)
        if args.ray is not None and importlib.util.find_spec("ray") is None:
            raise ValueError("--ray needs Ray: pip install 'transparent-grasp[ray]' (make test-all installs it)")
        config = BenchmarkConfig(**fields)
        if config.dataset:
            scene_count(config)  # lists the frames: a wrong path fails here, naming it
            make_estimators(config)  # render-setting warnings do not apply to recorded frames
        else:
            check_estimators(config)
    except (ValueError, TypeError, FileNotFoundError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    backend = dict(workers=args.workers, ray_address=args.ray or None, use_ray=args.ray is not None)
    try:
        if args.mode == "clear":
            from eval.clearing import clearing_table, run_clearing

            print(clearing_table(run_clearing(config, args.out, list(range(config.scenes)))))
            return 0
        if args.splits:
            print(summarize_splits(config, run_splits(config, args.splits, args.out, **backend), args.out,
                                   args.protocol))
        else:
            records = run(config, args.out, **backend)
            print(summarize(records, args.out, config, args.protocol))
    except KeyboardInterrupt:  # the workers are stopped; every finished scene is committed
        print(f"interrupted: {scenes_done(args.out)} scenes done, rerun the same command to resume", file=sys.stderr)
        return 130
    except (ValueError, OSError, CheckpointError, SceneCrash) as err:  # a refused resume, an unwritable --out, ...
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"\n{time.perf_counter() - start:.0f} s this run; outputs in {args.out}")
    return 0


def console() -> None:
    """Entry point of the `tgrasp-bench` console script."""
    raise SystemExit(main())


if __name__ == "__main__":
    raise SystemExit(main())
