"""A candidate checkpoint against the shipped one, on validation scenes of train instances.

    python -m studies.checkpoints.choose --estimator stereopose --candidate RUN_DIR \
        --shipped assets/checkpoints/stereopose_cpu [--objects 100] [--promote] \
        [--out results/checkpoint_choice/stereopose]

Both run as `--estimator` on the same validation objects (`studies.checkpoints.validation`:
--objects per category from scenes of that category alone and as many from scenes drawn as the
benchmark draws them). The candidate is better when its mean-over-categories 10deg5cm AP is
higher; the paired bootstrap interval of the difference is reported beside it. With --promote a
better candidate's files replace the shipped ones (a worse one changes nothing). Written:
OUT/choice.json and OUT/choice.md.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from assets import CATEGORIES
from assets.cache import cache_dir
from common.atomic import atomic_write_text
from studies.checkpoints.validation import cached_rows, paired_difference, score_table

SHIPPED_FILES = ("model.pt", "config.json", "train.json", "render_settings.json", "loss_curve.png", "loss_log.jsonl")
"""What a promotion copies from the candidate into the shipped directory."""
COLUMNS = ("3D25", "3D50", "10deg5cm", "10deg10cm")


def decide(shipped: dict, candidate: dict, difference: dict) -> dict:
    """The verdict: better when the candidate's mean 10deg5cm AP is above the shipped one's."""
    better = candidate["mean"]["10deg5cm"] > shipped["mean"]["10deg5cm"]
    return {"better": bool(better), "difference_10deg5cm": difference["difference"], "ci95": difference["ci95"]}


def promote(candidate: Path, shipped: Path) -> list[str]:
    """Copy the candidate's checkpoint files over the shipped ones; returns the names copied."""
    if not (candidate / "model.pt").is_file():
        raise FileNotFoundError(f"{candidate}: no model.pt")
    copied = []
    for name in SHIPPED_FILES:
        if (candidate / name).is_file():
            shutil.copyfile(candidate / name, shipped / name)
            copied.append(name)
    return copied


def markdown(result: dict) -> str:
    lines = [f"# {result['estimator']}: candidate against the shipped checkpoint (validation scenes)", "",
             f"Candidate `{result['candidate']}`, shipped `{result['shipped']}`; "
             f"{result['objects_per_category']} objects per category and scene kind (single, mixed).", "",
             "| checkpoint | category | " + " | ".join(COLUMNS) + " |", "|---" * (2 + len(COLUMNS)) + "|"]
    for which in ("shipped", "candidate"):
        for category, row in result["tables"][which].items():
            lines.append(f"| {which} | {category} | " + " | ".join(f"{row[c]:.1f}" for c in COLUMNS) + " |")
    verdict = result["verdict"]
    low, high = verdict["ci95"]
    lines += ["", f"Mean 10deg5cm AP, candidate - shipped: {verdict['difference_10deg5cm']:+.1f} "
              f"[{low:+.1f}, {high:+.1f}] (paired bootstrap, objects resampled). "
              f"Verdict: {'better' if verdict['better'] else 'not better'}"
              + (f"; promoted ({', '.join(result['promoted'])})." if result.get("promoted") else "; not promoted.")]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.checkpoints.choose", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--estimator", required=True, help="a registered estimator taking checkpoint=DIR")
    parser.add_argument("--candidate", required=True, type=Path)
    parser.add_argument("--shipped", required=True, type=Path)
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--promote", action="store_true", help="replace the shipped files when the candidate is better")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="default: results/checkpoint_choice/ESTIMATOR")
    args = parser.parse_args(argv)
    for path in (args.candidate, args.shipped):
        if not (path / "model.pt").is_file():
            print(f"error: {path}: no model.pt (not a checkpoint directory)", file=sys.stderr)
            return 2
    if args.objects < 1:
        print(f"error: --objects must be >= 1, got {args.objects}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(args.threads)
    out = args.out or Path("results/checkpoint_choice") / args.estimator
    cache, categories = cache_dir("checkpoint_validation"), tuple(args.categories)
    rows = {which: cached_rows(cache, args.estimator, path, categories, args.objects)
            for which, path in (("shipped", args.shipped), ("candidate", args.candidate))}
    tables = {which: score_table(r) for which, r in rows.items()}
    difference = paired_difference(rows["shipped"], rows["candidate"])
    result = {"command": "python -m studies.checkpoints.choose " + " ".join(argv if argv is not None else sys.argv[1:]),
              "estimator": args.estimator, "candidate": str(args.candidate), "shipped": str(args.shipped),
              "objects_per_category": args.objects, "tables": tables,
              "verdict": decide(tables["shipped"], tables["candidate"], difference)}
    if args.promote and result["verdict"]["better"]:
        result["promoted"] = promote(args.candidate, args.shipped)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "choice.json", json.dumps(result, indent=1) + "\n")
    atomic_write_text(out / "choice.md", markdown(result))
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
