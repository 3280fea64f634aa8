"""Train the eight ablation rows (and rows 1 and 8 from a second seed), score them on the same
test mugs, and write the table.

    python -m studies.ablation --data DIR --out results/ablation [--val-data DIR] [--steps 1500]
        [--batch-size 16] [--config cpu] [--set SECTION.FIELD=VALUE ...] [--rows 1 2 ... 8]
        [--seed 0] [--spread-seed 1 | --no-spread] [--parallel 2] [--objects 200] [--workers 2]
        [--n-boot 1000]

Every variant trains from scratch with the same data, steps x batch, schedule and seed (one
thread each, `--parallel` at a time); an interrupted command resumes: finished variants (their
train.json under OUT/<variant>/) are not trained again and partial runs continue from their
resume state under the cache dir. The evaluation is one benchmark run over the test mugs of
Table I (split test, mugs, scene seed 0, the first 200 objects, the env's default rendering) with
every variant as its own estimator; its records go to OUT/records.jsonl.gz. Writes
OUT/ablation.{md,json,png} and OUT/<variant>/{train.json, metrics.json, loss_curve.png, ...}.
"""
from __future__ import annotations

import argparse
import gzip
import hashlib
import shutil
import sys
from dataclasses import asdict
from pathlib import Path

from assets.cache import cache_dir
from eval.bench.config import BenchmarkConfig
from eval.benchmark import run
from eval.pose_errors import evaluate
from eval.records import read_records
from studies.ablation.table import ablation_table, write_table
from studies.ablation.training import Budget, train_missing
from studies.ablation.variants import ROWS, Variant, plan


def evaluation_config(variants: list[Variant], runs: dict[str, Path], objects: int, seed: int) -> BenchmarkConfig:
    """Table I's mug split (the same scenes and objects), with one estimator per variant."""
    return BenchmarkConfig(estimators=tuple(v.estimator_spec for v in variants),
                           estimator_kwargs={v.estimator_spec: {"checkpoint": str(runs[v.name])} for v in variants},
                           split="test", categories=("mug",), scenes=10000, objects=objects, seed=seed,
                           grasp=False, qualitative=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.ablation", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="StereoPose training shards (mug crops)")
    parser.add_argument("--val-data", default=None)
    parser.add_argument("--out", type=Path, default=Path("results/ablation"))
    parser.add_argument("--config", default="cpu")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    parser.add_argument("--rows", type=int, nargs="+", default=sorted(ROWS))
    parser.add_argument("--seed", type=int, default=0)
    spread = parser.add_mutually_exclusive_group()
    spread.add_argument("--spread-seed", type=int, default=1, help="rows 1 and 8 again from this seed")
    spread.add_argument("--no-spread", action="store_true")
    parser.add_argument("--parallel", type=int, default=2, help="variants trained at once (one thread each)")
    parser.add_argument("--objects", type=int, default=200)
    parser.add_argument("--eval-seed", type=int, default=0, help="the benchmark's scene seed (Table I: 0)")
    parser.add_argument("--workers", type=int, default=2, help="benchmark worker processes")
    parser.add_argument("--n-boot", type=int, default=1000)
    args = parser.parse_args(argv)
    try:
        if not Path(args.data, "manifest.json").is_file():
            raise ValueError(f"--data {args.data}: no manifest.json (make it with python -m perception.stereopose.datagen)")
        variants = plan(args.rows, args.seed, None if args.no_spread else args.spread_seed)
        budget = Budget(data=str(args.data), val_data=args.val_data, config=args.config, steps=args.steps,
                        batch_size=args.batch_size, overrides=tuple(args.set))
        if args.objects < 1 or args.n_boot < 10:
            raise ValueError("--objects must be >= 1 and --n-boot >= 10")
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        runs = train_missing(budget, variants, args.out, args.parallel)
    except RuntimeError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    config = evaluation_config(variants, runs, args.objects, args.eval_seed)
    names = hashlib.sha256(" ".join(v.name for v in variants).encode()).hexdigest()[:8]
    records = run(config, cache_dir("ablation", budget.key(), f"eval_{names}_{args.objects}_{args.eval_seed}"),
                  workers=args.workers)
    with open(records, "rb") as src, gzip.open(args.out / "records.jsonl.gz", "wb") as dst:
        shutil.copyfileobj(src, dst)
    result = ablation_table(evaluate(read_records(records)), variants, args.n_boot)
    for path in write_table(result, variants, asdict(budget), args.out):
        print(f"wrote {path}")
    print((args.out / "ablation.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
