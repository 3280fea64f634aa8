"""Validation AP against training samples seen, per estimator, with a fitted trend.

    python -m studies.checkpoints.learning_curve \
        --point stereopose=assets/checkpoints/stereopose_cpu --run stereopose=RUN_DIR \
        --point keypose=assets/checkpoints/keypose --run keypose=KEYPOSE_RUN_DIR \
        [--objects 100] [--out results/learning_curve]

A point is one checkpoint; `--run NAME=DIR` adds DIR's snapshots (snapshots/step-*, see
`train.snapshot_every`) and DIR itself. Its x is the samples seen over its whole lineage (train.json
"samples_seen_total"), its y the validation AP (`studies.checkpoints.validation`: --objects per
category from single-category and from mixed scenes). Per estimator and column the fit is
AP = a + b ln(samples) (least squares over its points); from it, the AP gained per doubling of the
samples and the samples at which the fit reaches a target (the paper's bottle 10deg5cm, 57.8),
each with a 95 % interval from resampling the validation objects (`curve_fit.bootstrap_fit`),
over every point and over the stage ends alone (a snapshot is mid-schedule, before its stage's
learning-rate decays; a run's own directory and a --point are stage ends).
Written: OUT/learning_curve.json and OUT/learning_curve.png.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from assets import CATEGORIES
from assets.cache import cache_dir
from common.atomic import atomic_write_text
from perception.training.lineage import checkpoint_lineage, samples_seen_total
from studies.checkpoints.curve_fit import bootstrap_fit, log_fit, samples_to_reach
from studies.checkpoints.validation import cached_rows, score_table

COLUMNS = ("10deg5cm", "3D50")
PAPER_BOTTLE_10DEG5CM = 57.8
"""The paper's StereoPose bottle 10deg5cm AP (its Table I)."""


def expand(items: list[str], runs: bool) -> list[tuple[str, Path]]:
    """NAME=DIR items -> (estimator, checkpoint) points; a run adds its snapshots before itself."""
    out = []
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ValueError(f"{item!r} must be ESTIMATOR=DIR")
        directory = Path(path)
        snapshots = sorted((directory / "snapshots").glob("step-*")) if runs else []
        for checkpoint in [*snapshots, directory]:
            if not (checkpoint / "model.pt").is_file():
                raise ValueError(f"{checkpoint}: no model.pt (not a checkpoint directory)")
            out.append((name, checkpoint))
    return out


def trend(points: list[dict], rows: list[list[dict]]) -> dict:
    """The log fits of `points` (per category and column), the samples at which the bottle
    10deg5cm fit reaches the paper's, and the bootstrap bands of those fits."""
    samples = [p["samples"] for p in points]
    keys = list(points[0]["tables"]) if points else []
    fits = {k: {c: log_fit(samples, [p["tables"][k][c] for p in points]) for c in COLUMNS} for k in keys}
    bands = {f"mean {c}": bootstrap_fit(samples, rows, "mean", c, score_table) for c in COLUMNS} if points else {}
    if "bottle" in keys:
        bands["bottle 10deg5cm"] = bootstrap_fit(samples, rows, "bottle", "10deg5cm", score_table,
                                                 target=PAPER_BOTTLE_10DEG5CM)
    return {"fits": fits, "bands": bands, "samples_to_paper_bottle_10deg5cm":
            samples_to_reach(fits.get("bottle", {}).get("10deg5cm"), PAPER_BOTTLE_10DEG5CM)}


def plot(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    panels = [("mean", c) for c in COLUMNS] + [("bottle", "10deg5cm")]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6))
    for ax, (category, column) in zip(axes, panels):
        for name, curve in curves.items():
            pts = sorted((p["samples"], p["tables"].get(category, {}).get(column)) for p in curve["points"])
            pts = [(x, y) for x, y in pts if y is not None]
            if not pts:
                continue
            line, = ax.plot([x for x, _ in pts], [y for _, y in pts], "o", mfc="none", label=f"{name} (snapshots hollow)")
            ends = sorted((p["samples"], p["tables"].get(category, {}).get(column)) for p in curve["points"] if p["stage_end"])
            ax.plot([x for x, _ in ends], [y for _, y in ends], "o", color=line.get_color())
            fit = (curve["stage_ends"]["fits"].get(category, {}).get(column)
                   or curve["fits"].get(category, {}).get(column))
            if fit:
                xs = np.geomspace(min(x for x, _ in pts), max(x for x, _ in pts) * 2, 50)
                ax.plot(xs, fit["a"] + fit["b"] * np.log(xs), "--", color=line.get_color(), lw=1)
        if category == "bottle":
            ax.axhline(PAPER_BOTTLE_10DEG5CM, color="grey", lw=0.8, ls=":", label="paper (StereoPose)")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("training samples seen (all stages)")
        ax.set_ylabel(f"validation AP {column} (%)")
        ax.set_title(f"{category} {column}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.checkpoints.learning_curve", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--point", action="append", default=[], metavar="ESTIMATOR=DIR")
    parser.add_argument("--run", action="append", default=[], metavar="ESTIMATOR=DIR")
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("results/learning_curve"))
    args = parser.parse_args(argv)
    try:
        points = expand(args.point, False) + expand(args.run, True)
        if not points:
            raise ValueError("give at least one --point or --run")
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(args.threads)
    cache, categories = cache_dir("checkpoint_validation"), tuple(args.categories)
    curves: dict[str, dict] = {}
    rows: dict[str, list[list[dict]]] = {}
    for name, checkpoint in points:
        lineage = checkpoint_lineage(checkpoint)
        rows.setdefault(name, []).append(cached_rows(cache, name, checkpoint, categories, args.objects))
        table = score_table(rows[name][-1])
        point = {"checkpoint": str(checkpoint), "samples": samples_seen_total(lineage), "stages": len(lineage),
                 "stage_end": checkpoint.parent.name != "snapshots", "tables": table}
        curves.setdefault(name, {"points": []})["points"].append(point)
        print(f"{name} {checkpoint}: {point['samples']} samples, 10deg5cm {table['mean']['10deg5cm']:.1f}, "
              f"3D50 {table['mean']['3D50']:.1f}", flush=True)
    for name, curve in curves.items():
        curve.update(trend(curve["points"], rows[name]))
        ends = [i for i, p in enumerate(curve["points"]) if p["stage_end"]]
        curve["stage_ends"] = trend([curve["points"][i] for i in ends], [rows[name][i] for i in ends])
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"command": "python -m studies.checkpoints.learning_curve " + " ".join(argv if argv is not None else sys.argv[1:]),
              "objects_per_category_and_kind": args.objects, "paper_bottle_10deg5cm": PAPER_BOTTLE_10DEG5CM,
              "curves": curves}
    atomic_write_text(args.out / "learning_curve.json", json.dumps(result, indent=1) + "\n")
    plot(curves, args.out / "learning_curve.png")
    for name, curve in curves.items():
        for label, part in (("every point", curve), ("stage ends", curve["stage_ends"])):
            for column in COLUMNS:
                fit, band = part["fits"].get("mean", {}).get(column), part["bands"].get(f"mean {column}")
                if fit is None or band is None:
                    print(f"{name} ({label}) mean {column}: n/a (fewer than two sample counts)")
                    continue
                low, high = band["per_doubling_ci95"]
                print(f"{name} ({label}) mean {column}: {fit['per_doubling']:+.1f} AP per doubling, 95 % interval "
                      f"[{low:+.1f}, {high:+.1f}] (points span {band['samples_span'][0]:.0f}-{band['samples_span'][1]:.0f})")
            reach = (part["bands"].get("bottle 10deg5cm") or {}).get("samples_to_target_ci95")
            print(f"{name} ({label}): samples to the paper's bottle 10deg5cm by the fit: "
                  f"{part['samples_to_paper_bottle_10deg5cm']} (95 % interval {reach}; None: never)")
    print(f"wrote {args.out / 'learning_curve.json'} and {args.out / 'learning_curve.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
