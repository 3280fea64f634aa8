"""How much two records files differ: `python -m eval.compare A B [--out DIFF.json]`.

Records are matched by (scene, object, estimator) (ground-truth records; spurious predictions are
only counted). Per estimator it reports how many matched records differ at all, how many grasp
outcomes flip (the success rates of A and B, and B − A paired: bootstrap 95 % interval and
McNemar's p), how many predictions appear in one file only, and, over records where both have a
prediction, the differences of the estimated poses:
translation (mm, median and max) and rotation (degrees, the angle of R_Aᵀ R_B, median and max).
The ground truths' largest translation difference (m) says whether the scenes themselves moved.
Used to state what moves across machines (docs/benchmark.md §Reproducibility).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from eval.records import read_records
from eval.stats import mcnemar_exact, paired_bootstrap
from eval.tables import format_table

WALL_CLOCK = ("latency_s", "scene_latency_s", "network_s", "solver_s")
"""Record fields that differ run to run on any machine; left out of "records differing"."""


def _key(record: dict) -> tuple[str, str, str]:
    return str(record["scene"]), str(record["object"]), record["estimator"]


def _rotation_deg(a, b) -> float:
    """Angle (degrees) of the rotation between rotation matrices `a` and `b`, from ‖a − b‖_F =
    2√2 sin(θ/2) (exact 0 for equal matrices, unlike the arccos of the trace)."""
    chord = np.linalg.norm(np.asarray(a, float) - np.asarray(b, float)) / (2.0 * np.sqrt(2.0))
    return float(np.degrees(2.0 * np.arcsin(np.clip(chord, 0.0, 1.0))))


def _stats(values: list[float]) -> dict:
    return {"n": len(values), "median": float(np.median(values)) if values else None,
            "max": float(np.max(values)) if values else None}


def _content(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in WALL_CLOCK}


def compare_records(a: list[dict], b: list[dict]) -> dict:
    """The differences of records `a` and `b` (see the module docstring) as a JSON-ready dict:
    {"matched", "only_a", "only_b", "spurious_a", "spurious_b", "gt_translation_max_m",
     "estimators": {NAME: {matched, differing, grasp_trials, grasp_flips, success_a, success_b,
                           success_b_minus_a: {diff, ci_low, ci_high, mcnemar_p} or None,
                           prediction_flips, translation_mm: {n, median, max}, rotation_deg: {...}}}}."""
    index_a = {_key(r): r for r in a if r["gt"] is not None}
    index_b = {_key(r): r for r in b if r["gt"] is not None}
    common = [k for k in index_a if k in index_b]
    per: dict[str, dict] = {}
    gt_shift = 0.0
    for key in common:
        ra, rb = index_a[key], index_b[key]
        e = per.setdefault(key[2], {"matched": 0, "differing": 0, "grasp_trials": 0, "grasp_flips": 0,
                                    "outcomes_a": [], "outcomes_b": [], "prediction_flips": 0, "t": [], "r": []})
        e["matched"] += 1
        e["differing"] += _content(ra) != _content(rb)
        gt_shift = max(gt_shift, float(np.max(np.abs(np.subtract(ra["gt"]["t"], rb["gt"]["t"])))))
        if ra["grasp"] is not None and rb["grasp"] is not None:
            e["grasp_trials"] += 1
            e["outcomes_a"].append(bool(ra["grasp"]["success"]))
            e["outcomes_b"].append(bool(rb["grasp"]["success"]))
            e["grasp_flips"] += e["outcomes_a"][-1] != e["outcomes_b"][-1]
        if (ra["pred"] is None) != (rb["pred"] is None):
            e["prediction_flips"] += 1
        elif ra["pred"] is not None:
            e["t"].append(1000.0 * float(np.linalg.norm(np.subtract(ra["pred"]["t"], rb["pred"]["t"]))))
            e["r"].append(_rotation_deg(ra["pred"]["R"], rb["pred"]["R"]))
    estimators = {}
    for name, e in per.items():
        trials = e["grasp_trials"]
        paired = paired_bootstrap(e["outcomes_b"], e["outcomes_a"]) if trials else None
        estimators[name] = {
            "matched": e["matched"], "differing": e["differing"], "grasp_trials": trials,
            "grasp_flips": e["grasp_flips"],
            "success_a": float(np.mean(e["outcomes_a"])) if trials else None,
            "success_b": float(np.mean(e["outcomes_b"])) if trials else None,
            "success_b_minus_a": None if paired is None else {
                "diff": paired["diff"], "ci_low": paired["ci_low"], "ci_high": paired["ci_high"],
                "mcnemar_p": mcnemar_exact(e["outcomes_b"], e["outcomes_a"])["p_value"]},
            "prediction_flips": e["prediction_flips"],
            "translation_mm": _stats(e["t"]), "rotation_deg": _stats(e["r"])}
    return {"matched": len(common), "only_a": len(index_a) - len(common), "only_b": len(index_b) - len(common),
            "spurious_a": sum(r["gt"] is None for r in a), "spurious_b": sum(r["gt"] is None for r in b),
            "gt_translation_max_m": gt_shift if common else None, "estimators": estimators}


def _percent(rate: float | None) -> float | None:
    return None if rate is None else 100.0 * rate


def _paired_cell(paired: dict | None) -> str:
    if paired is None:
        return "-"
    return (f"{100 * paired['diff']:+.1f} [{100 * paired['ci_low']:+.1f}, {100 * paired['ci_high']:+.1f}] "
            f"({paired['mcnemar_p']:.2g})")


def report(diff: dict) -> str:
    """The comparison as a plain-text table with a header line."""
    cell = lambda v, fmt: "-" if v is None else format(v, fmt)
    rows = []
    for name, e in diff["estimators"].items():
        rows.append([name, str(e["matched"]), str(e["differing"]),
                     f"{e['grasp_flips']}/{e['grasp_trials']}",
                     f"{cell(_percent(e['success_a']), '.1f')} / {cell(_percent(e['success_b']), '.1f')}",
                     _paired_cell(e["success_b_minus_a"]),
                     str(e["prediction_flips"]),
                     f"{cell(e['translation_mm']['median'], '.3g')} / {cell(e['translation_mm']['max'], '.3g')}",
                     f"{cell(e['rotation_deg']['median'], '.3g')} / {cell(e['rotation_deg']['max'], '.3g')}"])
    head = (f"{diff['matched']} records matched by (scene, object, estimator); {diff['only_a']} only in A, "
            f"{diff['only_b']} only in B; spurious predictions {diff['spurious_a']} / {diff['spurious_b']}; "
            f"ground truths moved at most {cell(diff['gt_translation_max_m'], '.3g')} m")
    table = format_table(["estimator", "matched", "differing", "grasp flips", "success A / B %",
                          "B − A pp [95 %] (McNemar p)", "pred flips",
                          "Δt mm med / max", "ΔR° med / max"], rows)
    return head + "\n\n" + table + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.compare", description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path, help="records file A (records.jsonl or .jsonl.gz)")
    parser.add_argument("b", type=Path, help="records file B")
    parser.add_argument("--out", type=Path, default=None, help="write the comparison as JSON here")
    args = parser.parse_args(argv)
    try:
        diff = compare_records(read_records(args.a), read_records(args.b))
        if not diff["matched"]:
            raise ValueError(f"{args.a} and {args.b} share no (scene, object, estimator) record")
    except (OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(report(diff), end="")
    if args.out:
        atomic_write_text(args.out, json.dumps({"a": str(args.a), "b": str(args.b), **diff}, indent=1,
                                               allow_nan=False) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
