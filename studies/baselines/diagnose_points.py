"""Why the point-cloud rivals (SPD, SGPA) fail where they fail: network NOCS against the truth.

    python -m studies.baselines.diagnose_points --estimator spd_gtdepth --checkpoint assets/checkpoints/spd \
        --split test --categories mug bottle --objects 60 30 [--seed 0] [--threads 1] \
        [--out results/spd_diagnose/spd_gtdepth.json]

The figures of StereoPose's diagnosis (`studies.stereopose.diagnose`, whose scene cache and
statistics this reuses) for the `*_gtdepth` estimators. Per category, env scenes of that category
alone (seed stream --seed, rendered once and cached under $TGRASP_CACHE_DIR/stereopose_scenes/,
as the checkpoint's render_settings.json records unless --render-as env, --spp and --render
FIELD=VALUE override) are taken in order until --objects objects (one count, or one per
category) with >= --min-pixels first-hit pixels in both views are measured. The network runs
exactly as the registered estimator does (`network_pass` then `fit`, on the exact depth); the
truth of each sampled point is the env's front NOCS map cropped as the depth (the training
target). Printed and written to JSON (with every per-object record and the render settings):

- per-channel NOCS MAE (x, y, z) and per-channel std of the predicted and the true NOCS of an
  object's points (mean over objects): the collapse figure;
- x-z spread ratio: predicted over true RMS x-z distance from the axis of revolution (body points);
- best-fit yaw |theta| about NOCS y: median, quantiles, fraction above 45 deg;
- mugs: the same, and the estimator's pose, per handle direction (toward / sideways / away);
- the estimator's pose: fraction within 10 deg / 5 cm and with 3D IoU > 0.5, Umeyama scale over
  the true scale ||extents||; the same for RANSAC + Umeyama on the true NOCS of the same points
  ('exact_nocs', the ceiling) and on two counterfactual network outputs (yaw and squeeze removed;
  true x-z with the network's y).
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from studies.baselines.diagnose_points_object import FITS, diagnose_points_object, truth_in_crop
from studies.harness import evaluated_objects, fmt, object_counts, run_categories, skipped_record
from studies.stereopose.diagnose import DIRECTIONS, yaw_figures
from studies.stereopose.diagnose_stats import distribution, fraction
from studies.scene_cache import add_scene_arguments

ESTIMATORS = ("spd_gtdepth", "sgpa_gtdepth")
"""The diagnosable estimators."""


def diagnose_scene(estimator, obs_dict: dict, info: dict, min_pixels: int) -> list[dict]:
    """Records of the evaluated objects of one scene (info with 'maps'), in slot order."""
    from perception import Observation

    obs = Observation.from_dict(obs_dict)
    net = estimator.network_pass(obs, ground_truth=info)
    estimates = [estimator.fit(net, k) for k in range(len(net.objects))]  # every row: estimate()'s draws
    row = {slot: k for k, (slot, _) in enumerate(net.objects)}
    records = []
    for o in evaluated_objects(obs_dict, info, min_pixels):
        slot = o["slot"]
        if slot not in row:
            records.append(skipped_record(o, estimator.last_failures))
            continue
        k = row[slot]
        truth, valid = truth_in_crop(info["maps"], net.boxes[k], estimator.config.model.crop_size,
                                     net.inputs[k]["pixels"], slot)
        records.append(diagnose_points_object(net.nocs[k], truth, valid, net.inputs[k]["points_camera"], o,
                                              estimates[k], estimator.last_failures.get(slot),
                                              net.reconstruction[k], estimator.seed))
    return records


def xyz(rows: list) -> dict | None:
    """{'x', 'y', 'z'} means over per-object (3,) rows (NaN rows ignored)."""
    a = np.array(rows, float).reshape(-1, 3)
    return dict(zip("xyz", np.nanmean(a, axis=0).tolist())) if len(a) else None


def fit_summary(rows: list[dict]) -> dict:
    """Fractions and distributions of one fit's per-object figures."""
    reasons: dict[str, int] = {}
    for x in rows:
        if not x["solved"]:
            key = re.sub(r"\d+(\.\d+)?", "#", x["reason"])
            reasons[key] = reasons.get(key, 0) + 1
    return {"objects": len(rows), "solved": fraction(x["solved"] for x in rows),
            "within_10deg_5cm": fraction(x["within_10deg_5cm"] for x in rows),
            "iou3d_above_0.5": fraction(x["iou3d_above_0.5"] for x in rows),
            **{k: distribution([x.get(k) for x in rows]) for k in ("rot_deg", "trans_cm", "scale_ratio", "iou3d")},
            "failure_reasons": reasons}


def summarize_category(records: list[dict]) -> dict:
    """The printed figures of one category's measured records."""
    out: dict = {"objects": len(records), "nocs_mae": xyz([r["mae"] for r in records]),
                 "nocs_std_pred": xyz([r["std_pred"] for r in records]),
                 "nocs_std_true": xyz([r["std_true"] for r in records]), **yaw_figures(records)}
    if records and records[0]["category"] == "mug":
        out["handle"] = {}
        for d in DIRECTIONS:
            sub = [r for r in records if r["handle_direction"] == d]
            out["handle"][d] = {"objects": len(sub), **yaw_figures(sub), "nocs_mae": xyz([r["mae"] for r in sub]),
                                "network_within_10deg_5cm": fraction(r["network"]["within_10deg_5cm"] for r in sub),
                                "network_iou3d_above_0.5": fraction(r["network"]["iou3d_above_0.5"] for r in sub)}
    for name in FITS:
        out[name] = fit_summary([r[name] for r in records if name in r])
    return out


def report_lines(category: str, s: dict) -> list[str]:
    """Human-readable lines of one category's summary."""
    lines = [f"== {category}: {s['objects']} objects ({s.get('skipped', 0)} skipped)"]
    for label, key in (("NOCS MAE", "nocs_mae"), ("std pred", "nocs_std_pred"), ("std true", "nocs_std_true")):
        m = s[key] or {}
        lines.append(f"  {label:9s} x {fmt(m.get('x'))}  y {fmt(m.get('y'))}  z {fmt(m.get('z'))}")

    def yaw_line(label: str, y: dict) -> str:
        a, sp = y["abs_yaw_deg"], y["spread_ratio"]
        return (f"  {label:22s} spread median {fmt(sp['median'], 2)} (q25 {fmt(sp['q25'], 2)}, q75 {fmt(sp['q75'], 2)})"
                f"  |yaw| median {fmt(a['median'], 1)} (q25 {fmt(a['q25'], 1)}, q75 {fmt(a['q75'], 1)}) deg,"
                f" > 45 deg {fmt(y['fraction_above_45deg'], 2)}")
    lines.append(yaw_line("x-z (body points)", s))
    for d, h in (s.get("handle") or {}).items():
        lines.append(yaw_line(f"handle {d} (n={h['objects']})", h)
                     + f"  network 10deg/5cm {fmt(h['network_within_10deg_5cm'], 2)}")
    for name in FITS:
        e = s[name]
        lines.append(f"  {name:29s} 10deg/5cm {fmt(e['within_10deg_5cm'])}  3D50 {fmt(e['iou3d_above_0.5'])}"
                     f"  solved {fmt(e['solved'])}  median rot {fmt(e['rot_deg']['median'], 1)} deg"
                     f"  trans {fmt(e['trans_cm']['median'], 2)} cm  scale ratio {fmt(e['scale_ratio']['median'])}"
                     f" (q10 {fmt(e['scale_ratio']['q10'])}, q90 {fmt(e['scale_ratio']['q90'])})  (n={e['objects']})")
    lines.append(f"  network failures: {s['network']['failure_reasons']}")
    return lines


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.baselines.diagnose_points", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--estimator", default="spd_gtdepth", choices=ESTIMATORS)
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the estimator's shipped one")
    add_scene_arguments(parser, ["mug", "bottle"])
    parser.add_argument("--out", type=Path, default=None, help="default: results/spd_diagnose/ESTIMATOR.json")
    args = parser.parse_args(argv)
    counts = object_counts(parser, args.objects, args.categories)
    out = args.out or Path(f"results/spd_diagnose/{args.estimator}.json")
    import drjit
    import torch

    from studies.scene_cache import render_choice
    from perception import make_estimator
    from perception.baselines.sgpa.estimator import SGPA_CHECKPOINT
    from perception.baselines.spd.estimator import SPD_CHECKPOINT

    torch.set_num_threads(args.threads)
    drjit.set_thread_count(args.threads)
    checkpoint = args.checkpoint or {"spd_gtdepth": SPD_CHECKPOINT, "sgpa_gtdepth": SGPA_CHECKPOINT}[args.estimator]
    estimator = make_estimator(args.estimator, checkpoint=checkpoint, device=args.device)
    args.spp, render = render_choice(checkpoint, args.spp, args.render, args.render_as == "trained")
    result: dict = {"command": "python -m studies.baselines.diagnose_points " + " ".join(argv or sys.argv[1:]),
                    "estimator": estimator.name, "checkpoint": str(checkpoint), "split": args.split,
                    "seed": args.seed, "estimator_seed": estimator.seed, "margin": estimator.margin,
                    "n_points": estimator.config.model.n_points,
                    "trained_render_settings": estimator.trained_render_settings}
    return run_categories(args, counts, render, lambda obs, info: diagnose_scene(estimator, obs, info, args.min_pixels),
                          summarize_category, report_lines, result, out, f"{estimator.name} diagnosis")


if __name__ == "__main__":
    main()
