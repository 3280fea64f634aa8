"""Turn a records file into metrics: `python -m eval.score RECORDS.jsonl [--out DIR] [--protocol nocs]`.

Prints, per category split (the paper's Table I: bottle, bottle+cup, mug) and overall, one row
per estimator; with `--out` writes `metrics.json`, `table.md`, `curves.json` and NOCS-style AP
curves (`curves_<estimator>.png`, `curves_mean.png`; not with `--no-plots`).

Protocols (docs/design.md §protocols), always labelled in the outputs: `all` (the default: every ground truth
and every prediction counts, each record's prediction is judged against its own ground truth;
`eval.ap`) and `nocs` (the NOCS evaluation code's rule: greedy matching to any same-category
object of the scene, pose AP only over pairs matched at 3D IoU > 0.1; `eval.nocs_protocol`),
so that figures can be set beside published NOCS / SPD / SGPA / StereoPose tables. Only the AP
columns and curves depend on the protocol.

metrics.json (docs/design.md §metrics) is

    {"protocol": "all" or "nocs",
     "splits":   {SPLIT: {ESTIMATOR: {COLUMN: value}}},
     "per_category": {CATEGORY: {ESTIMATOR: {COLUMN: value}}},
     "latency":  {SPLIT: {ESTIMATOR: {"n", "mean_s", "median_s"}}},
     "paired":   {"reference": NAME, "estimators": {ESTIMATOR: {...}}}   (only with a reference),
     "intervals": {...}                                                     (protocol all only)}

SPLIT is `bottle`, `bottle_cup`, `mug`, `all`. A split is present only when some record falls in
its categories, and an estimator row only when that estimator has a record there. COLUMN:
`3D25 3D50 3D75 oIoU25 oIoU50 5deg2cm 5deg5cm 10deg2cm 10deg5cm 10deg10cm` (AP in percent: the
mean over the split's categories that have ground truth; null if none has), `rot_err_deg`,
`trans_err_cm` (means over records with both a ground truth and a prediction; null if none),
`n_gt`, `n_pred`, `grasp` = {n, success_rate, ci_low, ci_high} (fractions, Wilson 95 %),
present only where grasps were recorded, and `ci95` = {COLUMN: {low, high, half_width}} (percent)
for 3D25 3D50 10deg5cm 10deg10cm recall_10deg5cm: 95 % intervals that resample test instances and
scenes (`eval.pose_intervals`; protocol `all` only, described by the top-level "intervals"
{n_boot, confidence, seed, instances_known, method}). "paired" rows hold {n, half_width,
rate_reference, rate_estimator, only_reference, only_estimator, p_mcnemar, diff, ci_low, ci_high,
p_bootstrap, n_boot}: diff = rate(estimator) − rate(reference), its paired-bootstrap 95 % interval
and half_width = (ci_high − ci_low) / 2. "per_category" has the same columns per category
(the only place a cup-only row appears). JSON has no NaN: undefined values are null.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assets.categories import CATEGORIES
from common.atomic import atomic_write_text
from eval.ap import (CM_THRESHOLDS, DEGREE_THRESHOLDS, IOU_COLUMNS, IOU_THRESHOLDS, POSE_COLUMNS,
                     average_precision, mean_ap, meets, within)
from eval.pose_errors import ErrorTable, evaluate
from eval.pose_intervals import BootstrapConfig, IntervalScorer
from eval.nocs_protocol import nocs_category_aps
from eval.records import read_records
from eval.stats import mcnemar_exact, paired_bootstrap, wilson_interval
from eval.tables import report

SPLITS: dict[str, tuple[str, ...]] = {"bottle": ("bottle",), "bottle_cup": ("bottle", "cup"),
                                      "mug": ("mug",), "all": CATEGORIES}
"""The paper's Table I category splits plus the overall one."""
AP_COLUMNS = list(IOU_COLUMNS) + list(POSE_COLUMNS)
COLUMNS = AP_COLUMNS + ["recall_10deg5cm", "rot_err_deg", "trans_err_cm", "n_gt", "n_pred", "grasp"]
DEFAULT_REFERENCE = "stereopose"
PROTOCOLS = ("all", "nocs")
"""Scoring protocols; the first is the default."""
INTERVAL_METHOD = ("estimate ± z·sqrt(V), V = 2 (V_instances + V_scenes) − V_both from three bootstraps on the same "
                   "draws (instances within category; scenes; both, as product weights), clipped to [0, 100] "
                   "(eval.pose_intervals)")


def _true_positives(table: ErrorTable, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Per AP column and curve, (T, len(rows)) booleans for the ranked records `rows` (with a
    prediction). NaN errors (spurious predictions) compare false: always false positives.
    Thresholds compare with `eval.ap`'s tolerance."""
    with np.errstate(invalid="ignore"):
        iou3d, oiou = table.iou3d[rows], table.oiou[rows]
        rot, trans = table.rot_err[rows], table.trans_err[rows]
        out = {col: meets(iou3d if kind == "iou3d" else oiou, thr)[None] for col, (kind, thr) in IOU_COLUMNS.items()}
        out.update({col: (within(rot, deg) & within(trans, cm))[None] for col, (deg, cm) in POSE_COLUMNS.items()})
        out["curve_iou3d"] = meets(iou3d[None], IOU_THRESHOLDS[:, None])
        out["curve_oiou"] = meets(oiou[None], IOU_THRESHOLDS[:, None])
        out["curve_rotation"] = within(rot[None], DEGREE_THRESHOLDS[:, None])     # translation unconstrained
        out["curve_translation"] = within(trans[None], CM_THRESHOLDS[:, None])    # rotation unconstrained
    return out


def category_aps(table: ErrorTable, estimator: str, category: str, protocol: str = "all") -> tuple[dict, dict]:
    """(AP fractions per column, AP curves) of one estimator and category under `protocol`;
    NaN without ground truth. `nocs` needs a table evaluated with `pairs=True`."""
    sel = (table.estimator == estimator) & (table.category == category)
    if protocol == "nocs":
        if table.pairs is None:
            raise ValueError("the nocs protocol needs evaluate(records, pairs=True)")
        return nocs_category_aps(table.pairs, table.score, sel & table.has_gt, sel & table.has_pred, table.key)
    n_gt = int(np.sum(sel & table.has_gt))
    rows = np.flatnonzero(sel & table.has_pred)
    aps, curves = {}, {}
    for col, tp in _true_positives(table, rows).items():
        ap = average_precision(table.score[rows], tp, n_gt)
        if col.startswith("curve_"):
            curves[col[6:]] = ap
        else:
            aps[col] = float(ap[0])
    return aps, curves


def _clean(x):
    """float NaN -> None, numpy scalars -> Python, recursively (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (float, np.floating)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def _grasp(outcomes: np.ndarray) -> dict | None:
    done = outcomes[outcomes >= 0]
    if not len(done):
        return None
    k, n = int(done.sum()), int(len(done))
    lo, hi = wilson_interval(k, n)
    return {"n": n, "success_rate": k / n, "ci_low": lo, "ci_high": hi}


def _mean(values: np.ndarray) -> float:
    """Correctly rounded mean (math.fsum): the same whatever the record order; NaN when empty."""
    return math.fsum(values.tolist()) / len(values) if len(values) else float("nan")


def recall_within(table: ErrorTable, sel: np.ndarray, categories, deg: float = 10.0, cm: float = 5.0) -> float:
    """Percent of the ground truths in `sel` whose own record's prediction is within deg / cm, per
    category then averaged as mAP is: the 10°5cm AP a perfect ranking would reach (protocol `all`).
    A score that ranks well closes the gap between this and the AP. NaN without ground truth."""
    per_cat = []
    with np.errstate(invalid="ignore"):
        hit = table.has_pred & within(table.rot_err, deg) & within(table.trans_err, cm)
    for c in categories:
        gt = sel & table.has_gt & (table.category == c)
        if gt.any():
            per_cat.append(np.sum(gt & hit) / np.sum(gt))
    return 100.0 * float(np.mean(per_cat)) if per_cat else float("nan")


def _row(table: ErrorTable, sel: np.ndarray, aps_by_cat: dict) -> dict:
    row = {col: 100.0 * mean_ap({c: a[col] for c, a in aps_by_cat.items()}) for col in AP_COLUMNS}
    row["recall_10deg5cm"] = recall_within(table, sel, list(aps_by_cat))
    both = sel & table.has_gt & table.has_pred
    row["rot_err_deg"] = _mean(table.rot_err[both])
    row["trans_err_cm"] = _mean(table.trans_err[both])
    row["n_gt"] = int(np.sum(sel & table.has_gt))
    row["n_pred"] = int(np.sum(sel & table.has_pred))
    grasp = _grasp(table.grasp[sel])
    if grasp is not None:
        row["grasp"] = grasp
    return row


def _latency(values: np.ndarray) -> dict:
    v = values[np.isfinite(values)]
    return {"n": int(len(v)), "mean_s": _mean(v),
            "median_s": float(np.median(v)) if len(v) else float("nan")}


def paired_grasp(table: ErrorTable, a: str, b: str, n_boot: int = 10000, seed: int = 0) -> dict:
    """Grasp outcomes of estimators `a` and `b` on the (scene, object) trials both attempted
    (ground-truth records with a grasp): McNemar exact test and paired bootstrap of rate(b) − rate(a)."""
    def outcomes(est):
        rows = np.flatnonzero((table.estimator == est) & table.has_gt & (table.grasp >= 0))
        return {table.trial[i]: bool(table.grasp[i]) for i in rows}
    oa, ob = outcomes(a), outcomes(b)
    common = [k for k in oa if k in ob]
    xa = np.array([oa[k] for k in common], bool)
    xb = np.array([ob[k] for k in common], bool)
    mc = mcnemar_exact(xb, xa)
    bs = paired_bootstrap(xb, xa, n_boot=n_boot, seed=seed)
    return {"n": len(common),
            "half_width": (bs["ci_high"] - bs["ci_low"]) / 2,
            "rate_reference": float(xa.mean()) if len(common) else float("nan"),
            "rate_estimator": float(xb.mean()) if len(common) else float("nan"),
            "only_reference": mc["only_b"], "only_estimator": mc["only_a"], "p_mcnemar": mc["p_value"],
            "diff": bs["diff"], "ci_low": bs["ci_low"], "ci_high": bs["ci_high"], "p_bootstrap": bs["p_value"],
            "n_boot": n_boot}


@dataclass
class Scores:
    metrics: dict
    """The metrics.json content."""
    curves: dict
    """curves.json: {"thresholds": {"iou", "degrees", "cm"}, "estimators": {ESTIMATOR: {CATEGORY:
    {kind: AP % per threshold}}}} with kind iou3d, oiou (IoU thresholds), rotation (degrees,
    translation unconstrained), translation (cm, rotation unconstrained)."""
    table: ErrorTable


def split_mislabelled(records: list[dict]) -> list[dict]:
    """The records as scored: one whose prediction names another category (`pred.category`) than
    its ground truth becomes two, the ground truth without a prediction (a miss of its category)
    and the prediction without a ground truth under the predicted category (a false positive
    there, `mislabelled_object` naming the object). A prediction without `pred.category` (records
    written before it was stored) counts as labelled with the record's category."""
    out = []
    for r in records:
        predicted = r["pred"].get("category", r["category"]) if r["pred"] is not None else r["category"]
        if r["gt"] is None or predicted == r["category"]:
            out.append(r)
            continue
        out.append({**r, "pred": None, "error": f"predicted as {predicted}"})
        out.append({**r, "category": predicted, "object": None, "gt": None, "grasp": None, "latency_s": None,
                    "mislabelled_object": r["object"]})
    return out


def score(records: list[dict], reference: str | None = None, workers: int = 1, protocol: str = "all",
          intervals: BootstrapConfig | None = BootstrapConfig()) -> Scores:
    """Score validated records. `reference`: the estimator the others are compared with on grasp
    success (paired); default `stereopose` when present, else no comparison. `protocol`: one of
    `PROTOCOLS` (see the module docstring). `intervals`: the bootstrap of the rows' `ci95`
    (protocol `all` only; None: no intervals)."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {', '.join(PROTOCOLS)}")
    records = split_mislabelled(records)
    table = evaluate(records, workers=workers, pairs=protocol == "nocs")
    estimators = list(dict.fromkeys(table.estimator.tolist()))
    cats_present = [c for c in CATEGORIES if np.any(table.category == c)]
    per_cat_aps, curves = {}, {}
    for est in estimators:
        curves[est] = {}
        for c in cats_present:
            per_cat_aps[est, c], cv = category_aps(table, est, c, protocol)
            if np.any((table.estimator == est) & (table.category == c) & table.has_gt):
                curves[est][c] = {k: 100.0 * v for k, v in cv.items()}
    metrics: dict = {"protocol": protocol, "splits": {}, "per_category": {}, "latency": {}}
    bootstrap = None
    if intervals is not None and protocol == "all" and len(records):
        instance = [str(r.get("instance") or "") for r in records]
        bootstrap = IntervalScorer(table, [str(scene) for scene, _ in table.trial], instance, intervals)
        metrics["intervals"] = {"n_boot": bootstrap.n_boot, "confidence": intervals.confidence,
                                "seed": intervals.seed, "instances_known": any(instance),
                                "method": INTERVAL_METHOD}
    groups = [("splits", s, cats) for s, cats in SPLITS.items()] + [("per_category", c, (c,)) for c in cats_present]
    for key, name, cats in groups:
        in_split = np.isin(table.category, cats)
        if not in_split.any():
            continue
        metrics[key][name] = {}
        if key == "splits":
            metrics["latency"][name] = {}
        for est in estimators:
            sel = in_split & (table.estimator == est)
            if not sel.any():
                continue
            aps = {c: per_cat_aps[est, c] for c in cats if np.any(sel & table.has_gt & (table.category == c))}
            row = metrics[key][name][est] = _row(table, sel, aps)
            if bootstrap is not None:
                row["ci95"] = bootstrap.row(est, list(aps), row)
            if key == "splits":
                metrics["latency"][name][est] = _latency(table.latency[sel])
    if reference is None and DEFAULT_REFERENCE in estimators:
        reference = DEFAULT_REFERENCE
    if reference is not None:
        if reference not in estimators:
            raise ValueError(f"reference estimator {reference!r} has no records; estimators: {', '.join(estimators)}")
        metrics["paired"] = {"reference": reference, "trials": "records with a ground truth and a grasp, "
                             "matched by (scene, object)",
                             "estimators": {e: paired_grasp(table, reference, e) for e in estimators if e != reference}}
    curves = {"protocol": protocol,
              "thresholds": {"iou": IOU_THRESHOLDS, "degrees": DEGREE_THRESHOLDS, "cm": CM_THRESHOLDS},
              "estimators": curves}
    return Scores(_clean(metrics), _clean(curves), table)


def score_records(records: list[dict], reference: str | None = None, workers: int = 1,
                  protocol: str = "all") -> dict:
    """The metrics.json dictionary of validated records (see the module docstring).

    `workers` > 1 starts that many processes for oIoU on large inputs ("spawn": a calling
    script needs the usual `if __name__ == "__main__":` guard)."""
    return score(records, reference=reference, workers=workers, protocol=protocol).metrics


def default_workers(cap: int = 8) -> int:
    """The CPUs this process may use, at most `cap`."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        n = os.cpu_count() or 1
    return max(1, min(cap, n))


def write_outputs(scores: Scores, out: str | os.PathLike, plots: bool = True) -> list[Path]:
    """Write metrics.json, table.md, curves.json and (with `plots`) the curve PNGs to `out`, each
    atomically (a failed write leaves the earlier file whole; its OSError names the file);
    returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "metrics.json", out / "table.md", out / "curves.json"]
    atomic_write_text(paths[0], json.dumps(scores.metrics, indent=1, allow_nan=False) + "\n")
    atomic_write_text(paths[1], f"# Pose and grasp metrics (protocol `{scores.metrics['protocol']}`)\n\n"
                      + report(scores.metrics, markdown=True))
    atomic_write_text(paths[2], json.dumps(scores.curves, allow_nan=False) + "\n")
    if not plots:
        return paths
    from eval.plots import plot_curves, plot_mean_curves  # matplotlib only when plotting

    for est, per_cat in scores.curves["estimators"].items():
        if per_cat:
            paths.append(plot_curves(per_cat, scores.curves["thresholds"], out / f"curves_{_safe(est)}.png", est))
    paths.append(plot_mean_curves(scores.curves, out / "curves_mean.png"))
    return paths


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.score", description=__doc__.split("\n\n")[0])
    parser.add_argument("records", help="JSON Lines records file (eval.records format)")
    parser.add_argument("--out", help="directory for metrics.json, table.md, curves.json and PNG curves")
    parser.add_argument("--reference", help="estimator to compare grasp success against "
                        f"(default: {DEFAULT_REFERENCE} when present)")
    parser.add_argument("--workers", type=int, default=None, help="processes for oIoU (default: the CPUs available)")
    parser.add_argument("--protocol", default=PROTOCOLS[0], choices=PROTOCOLS,
                        help="all: every ground truth and prediction counts (default); nocs: the NOCS "
                        "evaluation code's matching, pose AP over pairs matched at 3D IoU > 0.1")
    parser.add_argument("--no-plots", action="store_true", help="with --out: skip the curve PNGs")
    parser.add_argument("--n-boot", type=int, default=BootstrapConfig.n_boot,
                        help="bootstrap replicates of the Table I intervals (0: no intervals)")
    parser.add_argument("--markdown", action="store_true", help="print markdown tables")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        records = read_records(args.records)
        if not records:
            raise ValueError(f"{args.records} holds no records")
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    t_read = time.perf_counter() - t0
    try:
        intervals = BootstrapConfig(n_boot=args.n_boot) if args.n_boot else None
        scores = score(records, reference=args.reference, workers=args.workers or default_workers(),
                       protocol=args.protocol, intervals=intervals)
    except ValueError as e:  # an unknown --reference, a bad --n-boot
        print(f"error: {e}", file=sys.stderr)
        return 2
    t_score = time.perf_counter() - t0 - t_read
    print(report(scores.metrics, markdown=args.markdown), end="")
    print(f"\n{len(records)} records from {args.records}: read {t_read:.1f} s, scored {t_score:.1f} s")
    if args.out:
        try:
            paths = write_outputs(scores, args.out, plots=not args.no_plots)
        except OSError as e:  # a full disk, an unwritable --out: the message names the file
            print(f"error: {e}", file=sys.stderr)
            return 2
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
