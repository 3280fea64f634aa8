"""The StereoPose diagnosis per context group: how the figures change with pose, occlusion and crop content.

    groups = group_figures(records)      # {factor: {group: figures}}, factors of diagnose_context.FACTORS
    lines = group_lines(groups)

A record's pose is the estimator's own ('network_final' where the yaw head turned a canonical
solve back, else 'network').
"""
from __future__ import annotations

import numpy as np

from studies.harness import fmt
from studies.stereopose.diagnose_context import FACTORS
from studies.stereopose.diagnose_stats import distribution, fraction


def estimator_pose(record: dict) -> dict:
    """The estimator's pose errors of a diagnosis record."""
    return record.get("network_final", record["network"])


def figures(records: list[dict]) -> dict:
    """{objects, within_10deg_5cm, rot_deg / trans_cm medians, NOCS MAE front (x, y, z), x-z spread
    median, |best-fit yaw| median, yaw classifier median |error| and within 10 deg (when measured)}."""
    poses = [estimator_pose(r) for r in records]
    mae = np.array([r["mae_front"] for r in records], float).reshape(-1, 3)
    yaw_errors = [abs(r["yaw_error_deg"]) for r in records if r.get("yaw_error_deg") is not None]
    out = {"objects": len(records), "within_10deg_5cm": fraction(p["within_10deg_5cm"] for p in poses),
           "rot_deg_median": distribution([p.get("rot_deg") for p in poses])["median"],
           "trans_cm_median": distribution([p.get("trans_cm") for p in poses])["median"],
           "nocs_mae_front": dict(zip("xyz", np.nanmean(mae, axis=0).tolist())) if len(mae) else None,
           "spread_ratio_median": distribution([r["spread_ratio"] for r in records])["median"],
           "abs_yaw_deg_median": distribution([abs(r["yaw_deg"]) for r in records])["median"]}
    if yaw_errors:
        out["yaw_classifier_abs_error_deg_median"] = float(np.median(yaw_errors))
        out["yaw_classifier_within_10deg"] = fraction(v <= 10 for v in yaw_errors)
    return out


def group_figures(records: list[dict]) -> dict:
    """{factor: {group: figures}} over the records that carry context ('groups'), groups sorted by name;
    plus 'context': the mean other-glass crop fraction, visible fraction and the tipped fraction."""
    with_context = [r for r in records if "groups" in r]
    out: dict = {}
    for factor in FACTORS:
        names = sorted({r["groups"][factor] for r in with_context})
        out[factor] = {g: figures([r for r in with_context if r["groups"][factor] == g]) for g in names}
    out["context"] = {"other_glass_fraction": distribution([r["other_glass_fraction"] for r in with_context]),
                      "visible_fraction": distribution([r["visible_fraction"] for r in with_context]),
                      "tipped": fraction(r["groups"]["pose"] == "tipped" for r in with_context)}
    return out


def group_lines(groups: dict) -> list[str]:
    """Printed lines of `group_figures`."""
    c = groups["context"]
    lines = [f"  context: other glass in crop mean {fmt(c['other_glass_fraction']['mean'])} (median "
             f"{fmt(c['other_glass_fraction']['median'])}), visible fraction mean {fmt(c['visible_fraction']['mean'])}, "
             f"tipped {fmt(c['tipped'], 2)}"]
    for factor in FACTORS:
        for name, f in groups[factor].items():
            m = f["nocs_mae_front"] or {}
            yaw = (f"  yaw cls |err| med {fmt(f.get('yaw_classifier_abs_error_deg_median'), 1)}"
                   f" <=10 {fmt(f.get('yaw_classifier_within_10deg'), 2)}") if "yaw_classifier_within_10deg" in f else ""
            lines.append(f"  {factor:12s} {name:17s} n={f['objects']:3d}  10deg/5cm {fmt(f['within_10deg_5cm'], 2)}"
                         f"  rot med {fmt(f['rot_deg_median'], 1)}  MAE xyz {fmt(m.get('x'))} {fmt(m.get('y'))}"
                         f" {fmt(m.get('z'))}  spread {fmt(f['spread_ratio_median'], 2)}"
                         f"  |yaw| {fmt(f['abs_yaw_deg_median'], 1)}{yaw}")
    return lines
