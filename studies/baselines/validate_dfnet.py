"""Choose the DFNet checkpoint by what it is for: the completed-depth rivals' poses on validation scenes.

    python -m studies.baselines.validate_dfnet --candidates DIR [DIR ...] [--objects 150] \
        [--estimators spd_completed sgpa_completed] [--seed 130013] [--workers 2] \
        [--out results/dfnet_validation/pose]

Each candidate DFNet completes the depth of the same env scenes of *train-split instances*
(bottles, cups and mugs together; seed stream `scene_cache.VALIDATION_SEED`; env defaults,
active-stereo sensor) for each of --estimators, through `eval.benchmark` (pose only, no grasps;
OUT/<candidate>/ holds its records and tables). Per candidate: AP of Table I's columns (3D25,
3D50, 10deg5cm, 10deg10cm) per estimator and category, and their mean (the table mean). The
choice is the candidate with the highest table mean (ties: the earlier candidate, list the
current checkpoint first). Printed, and written to OUT/validation.json and OUT/validation.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from assets import CATEGORIES
from studies.scene_cache import VALIDATION_SEED

COLUMNS = ("3D25", "3D50", "10deg5cm", "10deg10cm")


def candidate_name(path: Path, index: int) -> str:
    """A folder name for candidate `index` at `path` (its last two path parts)."""
    return f"{index}_" + "_".join(path.resolve().parts[-2:])


def candidate_table(metrics: dict, estimators: list[str]) -> dict:
    """{estimator: {category: {column: AP}}, 'mean': table mean} from a benchmark metrics.json."""
    per_category = metrics["per_category"]
    table: dict = {}
    for estimator in estimators:
        table[estimator] = {c: {k: float(per_category[c][estimator][k]) for k in COLUMNS}
                            for c in CATEGORIES if c in per_category and estimator in per_category[c]}
    cells = [v for e in estimators for row in table[e].values() for v in row.values()]
    table["mean"] = float(np.mean(cells)) if cells else float("nan")
    return table


def choose(tables: dict[str, dict]) -> str:
    """The candidate with the highest table mean; ties keep the earlier one."""
    names = list(tables)
    return max(names, key=lambda n: (round(tables[n]["mean"], 6), -names.index(n)))


def markdown(tables: dict, chosen: str, estimators: list[str]) -> str:
    lines = ["# DFNet candidates on the completed-depth rivals (validation scenes of train instances)", "",
             f"Chosen: `{chosen}` (highest mean AP over {', '.join(COLUMNS)}, estimators and categories).", "",
             "| candidate | table mean | " + " | ".join(f"{e} {c}" for e in estimators for c in CATEGORIES) + " |",
             "|---" * (2 + len(estimators) * len(CATEGORIES)) + "|"]
    for name, t in tables.items():
        cells = []
        for e in estimators:
            for c in CATEGORIES:
                row = t[e].get(c)
                cells.append(" / ".join(f"{row[k]:.1f}" for k in COLUMNS) if row else "-")
        lines.append(f"| {name} | {t['mean']:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.baselines.validate_dfnet", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--candidates", type=Path, nargs="+", required=True, help="DFNet checkpoint directories")
    parser.add_argument("--estimators", nargs="+", default=["spd_completed", "sgpa_completed"])
    parser.add_argument("--objects", type=int, default=150, help="validation objects (all categories together)")
    parser.add_argument("--seed", type=int, default=VALIDATION_SEED, help="validation scene seed stream")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("results/dfnet_validation/pose"))
    args = parser.parse_args(argv)
    for path in args.candidates:
        if not (path / "model.pt").is_file():
            parser.error(f"candidate {path} has no model.pt")
    if args.objects < 1:
        parser.error("--objects must be >= 1")
    from eval.benchmark import main as benchmark

    start = time.perf_counter()
    tables, runs = {}, {}
    for index, path in enumerate(args.candidates):
        name = candidate_name(path, index)
        out = args.out / name
        bench_args = ["--split", "train", "--seed", str(args.seed), "--categories", *CATEGORIES,
                      "--objects", str(args.objects), "--no-grasp", "--sensor", "active_stereo", "--qualitative", "0",
                      "--estimators", *args.estimators, "--workers", str(args.workers), "--out", str(out)]
        for estimator in args.estimators:
            bench_args += ["--estimator-arg", f"{estimator}.dfnet_checkpoint={path}"]
        run_start = time.perf_counter()
        benchmark(bench_args)
        tables[name] = candidate_table(json.loads((out / "metrics.json").read_text()), args.estimators)
        runs[name] = {"checkpoint": str(path), "benchmark_args": bench_args,
                      "seconds": time.perf_counter() - run_start}
        print(f"{name}: table mean {tables[name]['mean']:.1f} ({runs[name]['seconds']:.0f} s)", flush=True)
    chosen = choose(tables)
    md = markdown(tables, chosen, args.estimators)
    print(md)
    result = {"command": "python -m studies.baselines.validate_dfnet " + " ".join(argv if argv is not None
                                                                               else sys.argv[1:]),
              "seed": args.seed, "objects": args.objects, "estimators": args.estimators, "chosen": chosen,
              "chosen_checkpoint": runs[chosen]["checkpoint"], "tables": tables, "runs": runs,
              "wall_s": time.perf_counter() - start}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "validation.json").write_text(json.dumps(result, indent=1) + "\n")
    (args.out / "validation.md").write_text(md)
    print(f"wrote {args.out}/validation.json and validation.md")
    return result


if __name__ == "__main__":
    main()
