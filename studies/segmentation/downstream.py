"""What the learned masks cost downstream: a benchmark run with `--masks learned` against the same
run with the renderer's masks, estimator by estimator.

    python -m studies.segmentation.downstream --gt results/pose_eval_v2 --learned results/pose_eval_learned \
        --out results/segmentation/downstream_table1
    python -m studies.segmentation.downstream --gt results/bench --learned results/bench_learned \
        --out results/segmentation/downstream_bench

Each argument is a run directory (metrics.json + records) or a `--splits` directory of them; the
two must hold the same splits, and their ground-truth objects are paired by (scene, object).
Per split and estimator: the AP columns of both runs (`metrics.json`, the runs' own scoring) and
their difference; the share of objects within 10° / 5 cm and the grasp success (where grasps
were tried), each with the paired bootstrap 95 % interval of learned − gt over the same objects
(an object the segmenter missed, or labelled with another category, counts as outside / failed) and McNemar's exact p. Writes
OUT.json and OUT.md; the goal rows (StereoPose: 10°5cm within 3 points, grasp success within 5)
are marked met or missed.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from eval.ap import POSE_COLUMNS, within
from eval.pose_errors import evaluate
from eval.records import read_records
from eval.score import split_mislabelled
from eval.stats import mcnemar_exact, paired_bootstrap

COLUMNS = ("3D50", "10deg5cm", "10deg10cm")
GOALS = {"10deg5cm": 3.0, "grasp_success": 5.0}
"""Largest drop (points) of StereoPose with learned masks that meets the issue's goal."""


def run_dirs(root: Path) -> dict[str, Path]:
    """split name -> run directory: `root` itself when it holds metrics.json, else its subdirectories that do."""
    if (root / "metrics.json").exists():
        return {"run": root}
    runs = {p.name: p for p in sorted(root.iterdir()) if (p / "metrics.json").exists()}
    if not runs:
        raise FileNotFoundError(f"{root}: neither a run directory (metrics.json) nor a --splits directory of them")
    return runs


def records_of(run: Path) -> list[dict]:
    for name in ("records.jsonl.gz", "records.jsonl"):
        if (run / name).exists():
            return read_records(run / name)
    raise FileNotFoundError(f"{run}: no records.jsonl[.gz]")


def per_object(records: list[dict]) -> dict[str, dict[tuple, tuple[bool, int]]]:
    """estimator -> {(scene, object): (within 10° / 5 cm, grasp 1 / 0 / -1)} over ground-truth records;
    an estimate under another category than the object's is a miss, as the scorer counts it."""
    table = evaluate(split_mislabelled(records))
    deg, cm = POSE_COLUMNS["10deg5cm"]
    inside = within(table.rot_err, deg) & within(table.trans_err, cm)  # the scorer's test; NaN (no prediction): False
    out: dict[str, dict[tuple, tuple[bool, int]]] = {}
    for i in np.flatnonzero(table.has_gt):
        out.setdefault(str(table.estimator[i]), {})[tuple(table.trial[i])] = (bool(inside[i]), int(table.grasp[i]))
    return out


def paired(gt: dict[tuple, tuple[bool, int]], learned: dict[tuple, tuple[bool, int]], field: int) -> dict | None:
    """learned − gt in percent over the objects both runs hold (grasp: where both tried one)."""
    keys = sorted(set(gt) & set(learned), key=str)
    if field == 1:
        keys = [k for k in keys if gt[k][1] >= 0 and learned[k][1] >= 0]
    if not keys:
        return None
    a = np.array([bool(learned[k][field] > 0) if field == 1 else learned[k][0] for k in keys])
    b = np.array([bool(gt[k][field] > 0) if field == 1 else gt[k][0] for k in keys])
    boot = paired_bootstrap(a, b)
    return {"n": len(keys), "gt": 100 * float(b.mean()), "learned": 100 * float(a.mean()),
            "diff": 100 * boot["diff"], "ci95": [100 * boot["ci_low"], 100 * boot["ci_high"]],
            "mcnemar_p": mcnemar_exact(a, b)["p_value"]}


def compare(gt_root: Path, learned_root: Path) -> dict:
    """{split: {estimator: {ap: {column: {gt, learned, diff}}, within_10deg5cm, grasp_success}}}."""
    gt_runs, learned_runs = run_dirs(gt_root), run_dirs(learned_root)
    if set(gt_runs) != set(learned_runs):
        raise ValueError(f"the runs hold different splits: {sorted(gt_runs)} against {sorted(learned_runs)}")
    result = {}
    for split in gt_runs:
        metrics = [json.loads((runs[split] / "metrics.json").read_text()) for runs in (gt_runs, learned_runs)]
        objects = [per_object(records_of(runs[split])) for runs in (gt_runs, learned_runs)]
        rows = {}
        for name in [e for e in objects[0] if e in objects[1]]:
            aps = [m["splits"][split if split in m["splits"] else "all"][name] for m in metrics]
            rows[name] = {"ap": {c: {"gt": aps[0][c], "learned": aps[1][c], "diff": aps[1][c] - aps[0][c]}
                                 for c in COLUMNS},
                          "within_10deg5cm": paired(objects[0][name], objects[1][name], 0),
                          "grasp_success": paired(objects[0][name], objects[1][name], 1)}
        result[split] = rows
    return result


def goals(result: dict, estimator: str = "stereopose") -> dict:
    """The issue's downstream goals for `estimator`, per split: met when the drop is within the limit."""
    out = {}
    for split, rows in result.items():
        if estimator not in rows:
            continue
        row = rows[estimator]
        ap_drop = 0.0 - row["ap"]["10deg5cm"]["diff"] + 0.0  # no "-0.0"
        out[split] = {"10deg5cm_drop": ap_drop, "10deg5cm_met": bool(ap_drop <= GOALS["10deg5cm"])}
        if row["grasp_success"] is not None:
            drop = 0.0 - row["grasp_success"]["diff"] + 0.0
            out[split].update(grasp_drop=drop, grasp_met=bool(drop <= GOALS["grasp_success"]))
    return out


def markdown(result: dict, goal: dict) -> str:
    """One table row per split and estimator; the goal lines below."""
    fmt = lambda p: "" if p is None else (f"{p['gt']:.1f} → {p['learned']:.1f} ({p['diff']:+.1f} "  # noqa: E731
                                          f"[{p['ci95'][0]:+.1f}, {p['ci95'][1]:+.1f}], n {p['n']})")
    lines = ["| split | estimator | 3D50 gt → learned | 10°5cm gt → learned | 10°10cm gt → learned | "
             "within 10°/5 cm, % (learned − gt [95 % CI]) | grasp success, % |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for split, rows in result.items():
        for name, row in rows.items():
            aps = " | ".join(f"{row['ap'][c]['gt']:.1f} → {row['ap'][c]['learned']:.1f}" for c in COLUMNS)
            lines.append(f"| {split} | {name} | {aps} | {fmt(row['within_10deg5cm'])} | {fmt(row['grasp_success'])} |")
    lines.append("")
    for split, g in goal.items():
        text = f"- {split}: StereoPose 10°5cm drop {g['10deg5cm_drop']:+.1f} points (goal ≤ 3): " \
               f"{'met' if g['10deg5cm_met'] else 'MISSED'}"
        if "grasp_drop" in g:
            text += f"; grasp success drop {g['grasp_drop']:+.1f} points (goal ≤ 5): {'met' if g['grasp_met'] else 'MISSED'}"
        lines.append(text)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.segmentation.downstream", description=__doc__.split("\n\n")[0])
    parser.add_argument("--gt", type=Path, required=True, help="the run (or --splits directory) with the renderer's masks")
    parser.add_argument("--learned", type=Path, required=True, help="the same run with --masks learned")
    parser.add_argument("--out", type=Path, required=True, help="OUT.json and OUT.md are written")
    args = parser.parse_args(argv)
    try:
        result = compare(args.gt, args.learned)
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    goal = goals(result)
    text = markdown(result, goal)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out.with_suffix(".json"), json.dumps({"gt": str(args.gt), "learned": str(args.learned),
                                                                 "splits": result, "goals": goal}, indent=1) + "\n")
    atomic_write_text(args.out.with_suffix(".md"), text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
