"""The benchmark: every estimator on identical observations, pose and grasp tables, plots.

    python -m eval.benchmark --estimators stereopose spd_completed keypose oracle \
        --split test --scenes 20 --out out/bench [--workers 2] [--ray [ADDRESS]] [--mode clear]

Per scene: one reset and one render; every estimator estimates on that same observation; for
every object each estimator's best planned grasp is tried from the same saved physics state.
Records (DESIGN §8) are committed per scene, so an interrupted run (even `kill -9`) resumes with
nothing lost or duplicated. At the end `eval.score` writes metrics.json, table.md and AP curves,
and this command adds a grasp-success bar chart and qualitative sheets. `--mode clear` runs the
env's own table-clearing episodes instead and reports success rate and percent cleared.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

from eval.bench_config import DEFAULT_ESTIMATORS, BenchmarkConfig, scene_id
from eval.bench_store import RecordStore
from eval.bench_workers import run_local, run_ray
from eval.records import read_records
from eval.reports import grasp_bar_chart, qualitative_sheet
from eval.score import PROTOCOLS, score, write_outputs
from eval.tables import report
from perception import list_estimators
from perception.registry import make_estimator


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
    """Fail fast, before any rendering, on an unknown estimator or bad arguments."""
    for spec in config.estimators:
        make_estimator(spec, **config.estimator_kwargs.get(spec, {}))


def run(config: BenchmarkConfig, out: Path, workers: int = 1, ray_address: str | None = None,
        use_ray: bool = False, progress: bool = True) -> Path:
    """Run (or resume) the pose-and-grasp benchmark into `out`; returns the records path."""
    store = RecordStore(out, config)
    pending = [i for i in range(config.scenes) if scene_id(config, i) not in store.done]
    results = run_ray(config, pending, ray_address, workers) if use_ray else run_local(config, pending, workers)
    sheets = out / "qualitative"
    bar = tqdm(total=config.scenes, initial=config.scenes - len(pending), desc="benchmark", unit="scene",
               disable=not progress)
    for result in results:
        store.add(result.scene, result.records)
        if result.qualitative is not None:
            sheets.mkdir(exist_ok=True)
            qualitative_sheet(result.qualitative, sheets / f"{result.scene}.png")
        bar.update(1)
    bar.close()
    return store.records_path


def summarize(records_path: Path, out: Path, protocol: str = PROTOCOLS[0]) -> str:
    """Score the records under `protocol` (`eval.score`), write the tables and plots, return the
    printed report."""
    records = read_records(records_path)
    scores = score(records, protocol=protocol)
    write_outputs(scores, out)
    grasp_bar_chart(records, out / "grasp_success.png")
    return report(scores.metrics)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.benchmark", description=__doc__.split("\n\n")[0])
    parser.add_argument("--estimators", nargs="+", default=list(DEFAULT_ESTIMATORS),
                        help=f"known: {', '.join(list_estimators())}, or package.module:factory")
    parser.add_argument("--estimator-arg", action="append", default=[], metavar="SPEC.KEY=VALUE")
    parser.add_argument("--split", default="test", choices=("train", "test"))
    parser.add_argument("--categories", nargs="+", default=None)
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--objects", type=int, nargs=2, default=(1, 4), metavar=("MIN", "MAX"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=None)
    parser.add_argument("--sensor", default="active_stereo", choices=("active_stereo", "heuristic", "none"))
    parser.add_argument("--min-pixels", type=int, default=BenchmarkConfig.min_visible_pixels,
                        help="objects with fewer visible pixels in either view are not evaluated")
    parser.add_argument("--no-grasp", action="store_true", help="pose only, no grasp trials")
    parser.add_argument("--qualitative", type=int, default=3, help="scenes with qualitative sheets")
    parser.add_argument("--mode", default="trials", choices=("trials", "clear"))
    parser.add_argument("--protocol", default=PROTOCOLS[0], choices=PROTOCOLS,
                        help="scoring protocol (eval.score): all (default) or nocs (the NOCS evaluation code's)")
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                        help="run scenes as Ray tasks (a local instance without ADDRESS)")
    args = parser.parse_args(argv)
    try:
        fields = dict(estimators=tuple(args.estimators), estimator_kwargs=parse_kwargs(args.estimator_arg),
                      split=args.split, scenes=args.scenes, seed=args.seed, num_objects=tuple(args.objects),
                      image_size=tuple(args.image_size), depth_sensor=args.sensor, grasp=not args.no_grasp,
                      min_visible_pixels=args.min_pixels,
                      qualitative=args.qualitative)
        if args.categories:
            fields["categories"] = tuple(args.categories)
        if args.spp:
            fields["spp"] = args.spp
        config = BenchmarkConfig(**fields)
        check_estimators(config)
    except (ValueError, TypeError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.mode == "clear":
        from eval.clearing import clearing_table, run_clearing

        rows = run_clearing(config, args.out, list(range(config.scenes)))
        print(clearing_table(rows))
        return 0
    records = run(config, args.out, args.workers, args.ray or None, use_ray=args.ray is not None)
    print(summarize(records, args.out, protocol=args.protocol))
    print(f"\n{config.scenes} scenes in {time.perf_counter() - start:.0f} s this run; outputs in {args.out}")
    return 0


def console() -> None:
    """Entry point of the `tgrasp-bench` console script."""
    raise SystemExit(main())


if __name__ == "__main__":
    raise SystemExit(main())
