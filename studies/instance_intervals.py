"""Would more test instances per category narrow Table I's intervals? Measured on committed records.

    python -m studies.instance_intervals results/pose_eval_v2 --out results/instance_intervals

For every split directory under the given one (a `--splits` benchmark output: <split>/records.jsonl
or .jsonl.gz) and every estimator asked for, each Table I cell's variance is split into its
instance, scene and object parts by the scorer's three bootstraps (`eval.pose_intervals`:
I = instance part, S = scene part, E = object part, for m instances per category and n objects).
A test split with m' instances per category and n' objects (scenes in proportion) would have
the variance I·m/m' + (S + E)·n/n'. The command prints and writes the 95 % half-widths now, with
m' instances at the same n (`--instances`), and with the current instances at k times the
objects (`--objects-factor`), and per category the one-way ANOVA (method of moments) between-
instance variance of the 10°/5 cm hit with its intraclass correlation, as a check that needs no
bootstrap.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from eval.pose_errors import evaluate
from eval.pose_intervals import (INTERVAL_COLUMNS, BootstrapConfig, IntervalScorer, replicate_variances,
                                 variance_components)
from eval.records import read_records
from eval.score import SPLITS

Z95 = 1.959964


def records_file(directory: Path) -> Path | None:
    """The records file of one run directory (plain or gzipped), None without one."""
    for name in ("records.jsonl", "records.jsonl.gz"):
        if (directory / name).exists():
            return directory / name
    return None


def anova_component(hit: np.ndarray, groups: np.ndarray) -> dict:
    """Between-group variance component of the 0/1 outcomes `hit` (N,) grouped by `groups` (N,):
    one-way random-effects ANOVA (method of moments, unbalanced: n0 = (N − Σn_i²/N)/(k − 1)),
    clipped at 0; with the within variance and the intraclass correlation."""
    labels, index = np.unique(groups, return_inverse=True)
    k, n = len(labels), len(hit)
    if k < 2 or n <= k:
        return {"groups": int(k), "n": int(n), "mean": float(np.mean(hit)) if n else float("nan"),
                "between_var": float("nan"), "within_var": float("nan"), "icc": float("nan")}
    sizes = np.bincount(index, minlength=k).astype(float)
    means = np.bincount(index, weights=hit, minlength=k) / sizes
    grand = hit.mean()
    msb = np.sum(sizes * (means - grand) ** 2) / (k - 1)
    msw = np.sum((hit - means[index]) ** 2) / (n - k)
    n0 = (n - np.sum(sizes ** 2) / n) / (k - 1)
    between = max(0.0, (msb - msw) / n0)
    return {"groups": int(k), "n": int(n), "mean": float(grand), "between_var": float(between),
            "within_var": float(msw), "icc": float(between / (between + msw)) if between + msw > 0 else 0.0}


def projection(parts: dict, instances_now: int, targets: list[int], factors: list[float]) -> dict:
    """95 % half-widths (points) now, at each target instance count (same objects), with the
    current instances at each objects factor, and with infinitely many instances."""
    scene_object = parts["scene"] + parts["object"]
    return {"half_width_now": Z95 * float(np.sqrt(parts["total"])),
            "instance_share": parts["instance"] / parts["total"] if parts["total"] > 0 else 0.0,
            "half_width_at_instances": {str(m): Z95 * float(np.sqrt(parts["instance"] * instances_now / m
                                                                       + scene_object)) for m in targets},
            "half_width_at_objects_factor": {str(k): Z95 * float(np.sqrt(parts["instance"] + scene_object / k))
                                             for k in factors},
            "half_width_limit": Z95 * float(np.sqrt(scene_object))}


def study_split(path: Path, split: str, estimators: list[str], targets: list[int], factors: list[float],
                config: BootstrapConfig) -> dict:
    """The variance parts and projections of one split's records (see the module docstring)."""
    records = read_records(path)
    table = evaluate(records)
    instance = np.array([str(r.get("instance") or "") for r in records])
    if np.all(instance[table.has_gt] == ""):
        raise ValueError(f"{path} has no 'instance' fields: its instances cannot be resampled")
    scorer = IntervalScorer(table, [str(r["scene"]) for r in records], instance, config)
    categories = [c for c in SPLITS[split] if np.any(table.category == c)]
    counts = {c: int(len(np.unique(instance[(table.category == c) & table.has_gt]))) for c in categories}
    out: dict = {"records": str(path), "scenes": int(len({str(r["scene"]) for r in records})),
                 "objects": int(len({(str(r["scene"]), r["object"]) for r in records if r["gt"] is not None})),
                 "instances_per_category": counts, "n_boot": scorer.n_boot, "estimators": {}, "anova_10deg5cm": {}}
    with np.errstate(invalid="ignore"):
        hit = (table.has_pred & (table.rot_err <= 10 + 1e-9) & (table.trans_err <= 5 + 1e-9)).astype(float)
    for name in estimators:
        if not np.any(table.estimator == name):
            raise ValueError(f"{path} has no records of estimator {name!r}")
        variances = replicate_variances(scorer.replicates(name, categories))
        cells = {}
        for column in INTERVAL_COLUMNS:
            parts = variance_components(**{k: variances[column][m] for k, m in
                                           (("v_both", "both"), ("v_instances", "instances"), ("v_scenes", "scenes"))})
            cells[column] = {"variance_parts": parts,
                             **projection(parts, min(counts.values()), targets, factors)}
        out["estimators"][name] = cells
        gt = (table.estimator == name) & table.has_gt
        out["anova_10deg5cm"][name] = {c: anova_component(hit[gt & (table.category == c)],
                                                          instance[gt & (table.category == c)]) for c in categories}
    return out


def median_narrowing(result: dict, key: str, at: str) -> float:
    """1 − the median over all cells with a positive width of (half-width at `at`) / (now)."""
    ratios = [cell[key][at] / cell["half_width_now"] for s in result["splits"].values()
              for cells in s["estimators"].values() for cell in cells.values() if cell["half_width_now"] > 0]
    return 1.0 - float(np.median(ratios)) if ratios else float("nan")


def report(result: dict, targets: list[int], factors: list[float]) -> str:
    """Markdown: the half-width table, the ANOVA intraclass correlations, the median narrowings."""
    head = (["split", "estimator", "column", "now"] + [f"m={m}" for m in targets] + [f"{k:g}× objects" for k in factors]
            + ["m→∞", "instance share"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for split, s in result["splits"].items():
        for est, cells in s["estimators"].items():
            for column, p in cells.items():
                row = ([f"{p['half_width_now']:.1f}"] + [f"{p['half_width_at_instances'][str(m)]:.1f}" for m in targets]
                       + [f"{p['half_width_at_objects_factor'][str(k)]:.1f}" for k in factors]
                       + [f"{p['half_width_limit']:.1f}", f"{100 * p['instance_share']:.0f} %"])
                lines.append(f"| {split} | {est} | {column} | " + " | ".join(row) + " |")
    icc = ["", "| split | estimator | category | 10°5cm hit rate | between-instance var | ICC |", "|---|---|---|---|---|---|"]
    for split, s in result["splits"].items():
        for est, per_cat in s["anova_10deg5cm"].items():
            for c, a in per_cat.items():
                icc.append(f"| {split} | {est} | {c} | {a['mean']:.3f} | {a['between_var']:.4f} | {a['icc']:.3f} |")
    summary = [f"median narrowing of the {sum(len(c) for s in result['splits'].values() for c in s['estimators'].values())}"
               " cells' half-widths:"]
    summary += [f"- {m} instances per category, same objects: {100 * result['narrowing']['instances'][str(m)]:.0f} %"
                for m in targets]
    summary += [f"- current instances, {k:g}× the objects: {100 * result['narrowing']['objects_factor'][str(k)]:.0f} %"
                for k in factors]
    return ("95 % half-widths (points) of Table I cells: now, with m test instances per category (same objects), "
            "with more objects of the current instances, and the limit of infinitely many instances\n\n"
            + "\n".join(lines + icc) + "\n\n" + "\n".join(summary) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.instance_intervals", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, help="a --splits benchmark output (RUNS/<split>/records.jsonl[.gz])")
    parser.add_argument("--estimators", nargs="+", default=["stereopose", "keypose", "spd_completed", "sgpa_completed"])
    parser.add_argument("--instances", type=int, nargs="+", default=[20, 30, 50, 100],
                        help="instances per category to project to (same number of objects)")
    parser.add_argument("--objects-factor", type=float, nargs="+", default=[2.0],
                        help="object counts (times the current) to project to, with the current instances")
    parser.add_argument("--n-boot", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="directory for instance_intervals.json and .md")
    args = parser.parse_args(argv)
    try:
        if not args.runs.is_dir():
            raise ValueError(f"{args.runs} is not a directory")
        if min(args.instances) < 1 or min(args.objects_factor) <= 0:
            raise ValueError("--instances must be >= 1 and --objects-factor > 0")
        config = BootstrapConfig(n_boot=args.n_boot, seed=args.seed, max_work=10 ** 12)
        splits = {d.name: records_file(d) for d in sorted(args.runs.iterdir()) if d.is_dir() and d.name in SPLITS}
        splits = {k: v for k, v in splits.items() if v is not None}
        if not splits:
            raise ValueError(f"{args.runs} has no <split>/records.jsonl[.gz] (split one of {', '.join(SPLITS)})")
        result: dict = {"command": "python -m studies.instance_intervals " + " ".join(argv or sys.argv[1:]),
                        "model": __doc__.split("\n\n")[2].replace("\n", " "),
                        "splits": {split: study_split(path, split, args.estimators, args.instances, args.objects_factor,
                                                      config) for split, path in splits.items()}}
    except (OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    result["narrowing"] = {
        "instances": {str(m): median_narrowing(result, "half_width_at_instances", str(m)) for m in args.instances},
        "objects_factor": {str(k): median_narrowing(result, "half_width_at_objects_factor", str(k))
                           for k in args.objects_factor}}
    text = report(result, args.instances, args.objects_factor)
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "instance_intervals.json", json.dumps(result, indent=1, allow_nan=False) + "\n")
        atomic_write_text(args.out / "instance_intervals.md", "# " + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
