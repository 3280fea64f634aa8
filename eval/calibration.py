"""Grasp calibration: success of grasps planned from oracle poses, exact and with pose noise.

    python -m eval.calibration --objects 100 --categories bottle cup mug \
        --estimators oracle oracle_5mm_5deg oracle_10mm_10deg oracle_20mm_20deg --out out/calibration

A mode of the benchmark, run by its scene runner: per category, test scenes of that category are
rendered (small, no depth sensor: the oracle reads only ground truth) until `--objects` objects
are evaluated, and every noise level (the registry's `oracle_<mm>mm_<deg>deg` estimators) plans
from its pose of each object; the best grasp is tried from the same saved physics state, so the
noise levels are paired on identical objects. The records are the benchmark's (OUT/<category>/
records.jsonl, resumable); this command adds calibration.json (success rate with Wilson 95 %
intervals, failure reasons and grasp kinds per category and level) and success_vs_noise.png.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from assets import CATEGORIES
from common.atomic import atomic_write_text
from eval.bench.config import BenchmarkConfig
from eval.benchmark import reported_scenes, run
from eval.records import read_records
from eval.stats import wilson_interval

DEFAULT_LEVELS = ("oracle", "oracle_5mm_5deg", "oracle_10mm_10deg", "oracle_20mm_20deg")


def calibration_config(category: str, estimators: tuple[str, ...], objects: int, seed: int = 0,
                       split: str = "test") -> BenchmarkConfig:
    """The benchmark run behind one category's calibration: the oracle needs no sensor and no
    image detail, so scenes are rendered small and every object counts however little it shows."""
    return BenchmarkConfig(estimators=estimators, split=split, categories=(category,), scenes=100 * objects,
                           objects=objects, seed=seed, num_objects=(3, 5), image_size=(128, 96), spp=1,
                           depth_sensor="none", min_visible_pixels=0, grasp=True, qualitative=0)


def summarise(records: list[dict]) -> dict:
    """{category: {estimator: {n, successes, rate, ci_low, ci_high, reasons, kinds}}} of the
    ground-truth records' grasp outcomes."""
    table: dict = {}
    for r in records:
        if r["gt"] is None or r["grasp"] is None:
            continue
        cell = table.setdefault(r["category"], {}).setdefault(r["estimator"], {"n": 0, "successes": 0,
                                                                            "reasons": Counter(), "kinds": Counter()})
        cell["n"] += 1
        cell["successes"] += int(r["grasp"]["success"])
        if not r["grasp"]["success"]:
            cell["reasons"][r["grasp"].get("reason") or "unknown"] += 1
        cell["kinds"][str(r["grasp"].get("kind"))] += 1
    for row in table.values():
        for cell in row.values():
            cell["rate"] = cell["successes"] / cell["n"]
            cell["ci_low"], cell["ci_high"] = wilson_interval(cell["successes"], cell["n"])
            cell["reasons"], cell["kinds"] = dict(cell["reasons"]), dict(cell["kinds"])
    return table


def format_table(table: dict, levels: list[str]) -> str:
    """Success rate [Wilson 95 % interval] per category (rows) and noise level (columns)."""
    lines = [f"{'category':10s}" + "".join(f"{name:>26s}" for name in levels)]
    for category, row in table.items():
        cells = [f"{100 * c['rate']:5.1f}% [{100 * c['ci_low']:4.1f}, {100 * c['ci_high']:5.1f}]"
                 if (c := row.get(name)) else "-" for name in levels]
        lines.append(f"{category:10s}" + "".join(f"{c:>26s}" for c in cells))
    return "\n".join(lines)


def plot(table: dict, levels: list[str], path: Path) -> None:
    """Success rate versus noise level, one line per category, Wilson intervals as error bars."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    x = np.arange(len(levels))
    for category, row in table.items():
        cells = [row[name] for name in levels if name in row]
        rate = np.array([c["rate"] for c in cells])
        err = np.maximum(0.0, [[c["rate"] - c["ci_low"] for c in cells], [c["ci_high"] - c["rate"] for c in cells]])
        ax.errorbar(x[:len(cells)], 100 * rate, yerr=100 * err, marker="o", capsize=3, label=category)
    ax.set_xticks(x, [name.replace("oracle_", "").replace("_", "/") if name != "oracle" else "exact" for name in levels])
    ax.set_xlabel("oracle pose noise (translation / rotation)")
    ax.set_ylabel("grasp success (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.calibration", description=__doc__.split("\n\n")[0])
    parser.add_argument("--objects", type=int, default=100, help="grasped objects per category and noise level")
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--estimators", nargs="+", default=list(DEFAULT_LEVELS),
                        help="noise levels as registry names: oracle, oracle_<mm>mm_<deg>deg")
    parser.add_argument("--split", default="test", choices=("train", "test"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("out/calibration"))
    args = parser.parse_args(argv)
    start = time.perf_counter()
    try:
        configs = {c: calibration_config(c, tuple(args.estimators), args.objects, args.seed, args.split)
                   for c in args.categories}
        records = []
        for category, config in configs.items():
            path = run(config, args.out / category, workers=args.workers)
            done = read_records(path)
            records += [r for r in done if r["scene"] in reported_scenes(config, done)]
    except (ValueError, TypeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    table = summarise(records)
    print(format_table(table, args.estimators))
    summary = {"command": {"objects": args.objects, "categories": args.categories, "estimators": args.estimators,
                           "split": args.split, "seed": args.seed},
               "render": {"image_size": [128, 96], "spp": 1, "depth_sensor": "none"},
               "wall_time_s": time.perf_counter() - start, "results": table}
    atomic_write_text(args.out / "calibration.json", json.dumps(summary, indent=1) + "\n")
    plot(table, args.estimators, args.out / "success_vs_noise.png")
    print(f"wrote calibration.json and success_vs_noise.png to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
