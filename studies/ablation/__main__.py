"""Train the eight ablation rows (and rows 1 and 8 from a second seed), evaluate each on the same
test mugs as soon as it has trained, and write the table.

    python -m studies.ablation --data DIR --out results/ablation [--val-data DIR] [--steps 1500]
        [--batch-size 16] [--config cpu] [--train-categories mug] [--set SECTION.FIELD=VALUE ...]
        [--rows 1 2 ... 8] [--seed 0] [--spread-seed 1 | --no-spread] [--parallel 2] [--objects 200]
        [--eval-seed 0] [--n-boot 1000] [--table-only]

Every variant trains from scratch with the same data, steps x batch, schedule and seed (one
thread each, `--parallel` at a time), on the training samples of `--train-categories` (default
the mugs of mixed-category shards: `data.categories`). When a variant has trained, it is
evaluated alone (`studies.ablation.evaluation`: Table I's test mugs, split test, scene seed
`--eval-seed`, the first `--objects` objects, the env's default rendering, no grasps; the scenes
are rendered once for all variants) and OUT/<variant>/ gets its records.jsonl.gz, metrics.json
and eval.json beside train.json, config.json, loss log and curve; the table is rewritten.

Resumable across machines: a variant whose OUT/<variant>/ holds a finished train.json and an
evaluation for the same budget, objects and eval seed is neither trained nor evaluated again (its
weights, under the cache dir, need not exist); a partial run in the cache resumes. The table
(OUT/ablation.{md,json,png}) is assembled from the variants' kept records, paired object by
object; with rows missing it is written marked partial, naming them. `--table-only` writes it
from what OUT holds, training nothing.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import asdict
from pathlib import Path

from assets import CATEGORIES
from eval.pose_errors import evaluate
from perception.stereopose.shards import read_manifest
from studies.ablation.evaluation import evaluate_variant, evaluation_key, is_evaluated, kept_records
from studies.ablation.table import COLUMNS, ablation_table, write_table
from studies.ablation.training import Budget, is_finished, train_each
from studies.ablation.variants import ROWS, Variant, plan


def is_done(out: Path, variant: Variant, key: dict) -> bool:
    """Trained and evaluated for `key`: kept under `out/<variant>/`, weights or not."""
    return is_finished(out / variant.name) and is_evaluated(out / variant.name, key)


def write_partial_table(variants: list[Variant], out: Path, key: dict, budget: Budget, n_boot: int) -> list[Variant]:
    """The table of the variants done (marked partial when some are not); returns the missing ones."""
    done = sorted((v for v in variants if is_done(out, v, key)), key=lambda v: (v.seed, v.row))  # table order
    missing = [v for v in variants if v not in done]
    if missing:
        print(f"ablation: not evaluated yet: {', '.join(v.name for v in missing)}", flush=True)
    if not done:
        print("ablation: no variant is done yet: no table", flush=True)
        return missing
    records = [r for v in done for r in kept_records(out / v.name)]
    result = ablation_table(evaluate(records), done, n_boot)
    for path in write_table(result, done, asdict(budget), out, tuple(v.name for v in missing)):
        print(f"wrote {path}", flush=True)
    return missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.ablation", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="StereoPose training shards (stereopose-shards-v1)")
    parser.add_argument("--val-data", default=None)
    parser.add_argument("--out", type=Path, default=Path("results/ablation"))
    parser.add_argument("--config", default="cpu")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--train-categories", nargs="+", default=["mug"], choices=list(CATEGORIES),
                        help="train on these categories' samples of --data (data.categories; default: mug)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    parser.add_argument("--rows", type=int, nargs="+", default=sorted(ROWS))
    parser.add_argument("--seed", type=int, default=0)
    spread = parser.add_mutually_exclusive_group()
    spread.add_argument("--spread-seed", type=int, default=1, help="rows 1 and 8 again from this seed")
    spread.add_argument("--no-spread", action="store_true")
    parser.add_argument("--parallel", type=int, default=2, help="variants trained at once (one thread each)")
    parser.add_argument("--objects", type=int, default=200)
    parser.add_argument("--eval-seed", type=int, default=0, help="the benchmark's scene seed (Table I: 0)")
    parser.add_argument("--n-boot", type=int, default=1000)
    parser.add_argument("--table-only", action="store_true", help="write the (partial) table from OUT; train nothing")
    args = parser.parse_args(argv)
    try:
        manifest = read_manifest(args.data)
        absent = sorted(set(args.train_categories) - set(manifest.categories))
        if absent:
            raise ValueError(f"--data {args.data} holds {', '.join(manifest.categories)}, not {', '.join(absent)}")
        variants = plan(args.rows, args.seed, None if args.no_spread else args.spread_seed)
        budget = Budget(data=str(args.data), val_data=args.val_data, config=args.config, steps=args.steps,
                        batch_size=args.batch_size, categories=tuple(args.train_categories), overrides=tuple(args.set))
        if args.objects < 1 or args.n_boot < 10:
            raise ValueError("--objects must be >= 1 and --n-boot >= 10")
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    key = evaluation_key(budget.key(), args.objects, args.eval_seed)
    todo = [] if args.table_only else [v for v in variants if not is_done(args.out, v, key)]
    skipped = [v.name for v in variants if v not in todo and not args.table_only]
    if skipped:
        print(f"ablation: already trained and evaluated: {', '.join(skipped)}", flush=True)

    def evaluate_and_table(variant: Variant, run: Path) -> None:
        print(f"ablation: evaluating {variant.name} on {args.objects} test mugs", flush=True)
        metrics = evaluate_variant(variant, run, args.out / variant.name, key, args.n_boot)
        print(f"ablation: {variant.name}: " + ", ".join(f"{c} {metrics[c]['ap']:.1f}" for c in COLUMNS), flush=True)
        write_partial_table(variants, args.out, key, budget, args.n_boot)

    failures = train_each(budget, todo, args.out, args.parallel, evaluate_and_table)
    missing = write_partial_table(variants, args.out, key, budget, args.n_boot)
    if (args.out / "ablation.md").exists():
        print((args.out / "ablation.md").read_text())
    if failures:
        print("error: " + "; ".join(failures), file=sys.stderr)
        return 1
    return 0 if not missing or args.table_only else 1


if __name__ == "__main__":
    sys.exit(main())
