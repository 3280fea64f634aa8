"""Would a checkpoint lose accuracy if the env rendered otherwise? Validation scenes, paired.

    python -m studies.checkpoints.render_change --estimator stereopose \
        --checkpoint assets/checkpoints/stereopose_cpu --set denoise_quality=fast \
        [--objects 100] [--margin 3] [--out results/render_change/stereopose]

The checkpoint runs on the validation objects of `studies.checkpoints.validation` (train-instance
scenes, single-category and benchmark-like) twice: rendered as it was trained, and with the
`--set FIELD=VALUE` RenderConfig changes on top. Reported per category and column: both AP tables,
and for the mean 10deg5cm and 3D50 AP the paired difference (changed - as trained) with its
bootstrap 95 % interval (objects resampled). The change is "no worse" when every interval's lower
end is above -`--margin` AP points (a non-inferiority test). Written: OUT/render_change.json, .md.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from assets import CATEGORIES
from assets.cache import cache_dir
from common.atomic import atomic_write_text
from studies.checkpoints.validation import cached_rows, paired_difference, score_table

COLUMNS = ("3D25", "3D50", "10deg5cm", "10deg10cm")
TESTED = ("10deg5cm", "3D50")


def verdict(differences: dict[str, dict], margin: float) -> dict:
    """No worse when every difference's 95 % interval stays above -margin."""
    return {"margin": margin, "no_worse": all(d["ci95"][0] > -margin for d in differences.values())}


def markdown(result: dict) -> str:
    lines = [f"# {result['estimator']}: rendered as trained against `{' '.join(result['changes'])}` (validation scenes)",
             "", f"Checkpoint `{result['checkpoint']}`, {result['objects_per_category']} objects per category and "
             "scene kind (single, mixed).", "",
             "| rendering | category | " + " | ".join(COLUMNS) + " |", "|---" * (2 + len(COLUMNS)) + "|"]
    for which, table in result["tables"].items():
        for category, row in table.items():
            lines.append(f"| {which} | {category} | " + " | ".join(f"{row[c]:.1f}" for c in COLUMNS) + " |")
    lines.append("")
    for column, d in result["differences"].items():
        low, high = d["ci95"]
        lines.append(f"- mean {column} AP, changed - as trained: {d['difference']:+.1f} [{low:+.1f}, {high:+.1f}]")
    v = result["verdict"]
    lines += ["", f"Verdict: {'no worse' if v['no_worse'] else 'not shown to be no worse'} "
              f"(every lower end above -{v['margin']:g} AP points)."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.checkpoints.render_change", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--estimator", required=True)
    parser.add_argument("--checkpoint", required=True, type=Path)
    parser.add_argument("--set", dest="changes", action="append", required=True, metavar="FIELD=VALUE")
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--margin", type=float, default=3.0, help="AP points a change may cost and still be no worse")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="default: results/render_change/ESTIMATOR")
    args = parser.parse_args(argv)
    if not (args.checkpoint / "model.pt").is_file():
        print(f"error: {args.checkpoint}: no model.pt (not a checkpoint directory)", file=sys.stderr)
        return 2
    if any("=" not in item for item in args.changes):
        print(f"error: every --set must be FIELD=VALUE, got {args.changes}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(args.threads)
    cache, categories = cache_dir("checkpoint_validation"), tuple(args.categories)
    rows = {"as trained": cached_rows(cache, args.estimator, args.checkpoint, categories, args.objects),
            "changed": cached_rows(cache, args.estimator, args.checkpoint, categories, args.objects,
                                   render_items=tuple(args.changes))}
    differences = {c: paired_difference(rows["as trained"], rows["changed"], column=c) for c in TESTED}
    result = {"command": "python -m studies.checkpoints.render_change " + " ".join(argv if argv is not None else sys.argv[1:]),
              "estimator": args.estimator, "checkpoint": str(args.checkpoint), "changes": args.changes,
              "objects_per_category": args.objects, "tables": {k: score_table(r) for k, r in rows.items()},
              "differences": differences, "verdict": verdict(differences, args.margin)}
    out = args.out or Path("results/render_change") / args.estimator
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "render_change.json", json.dumps(result, indent=1) + "\n")
    atomic_write_text(out / "render_change.md", markdown(result))
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
