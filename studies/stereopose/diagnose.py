"""Why StereoPose fails where it fails: network NOCS against the truth, solver ceilings.

    python -m studies.stereopose.diagnose --checkpoint DIR --split test --categories mug bottle \
        --objects 60 30 [--seed 0] [--scenes single|mixed] [--out results/stereopose_diagnose/diagnose.json] \
        [--threads 1]

Per category, env scenes of that category alone (--scenes single, the default) or scenes drawn
as the benchmark draws them (--scenes mixed: every category, 1-4 objects; the objects of the
category are measured) (seed stream --seed; for validation scenes of train instances
--split train --seed 130013, `scene_cache.VALIDATION_SEED`; rendered once and cached
under $TGRASP_CACHE_DIR/stereopose_scenes/; rendered as the checkpoint's render_settings.json
records unless --render-as env, --spp and --render FIELD=VALUE override) are taken in order
until --objects objects (one count, or one per category) with >= --min-pixels first-hit pixels
in both views are measured. Printed
and written to JSON (with every per-object record and the render settings):

- per-channel NOCS MAE (x, y, z) of the front and back maps, both views, at the sampled pixels;
- x-z spread ratio: predicted over true RMS x-z distance from the axis of revolution (body pixels);
- best-fit yaw |theta|: the rotation about NOCS y that best aligns the predicted x-z with the true
  x-z: median, quantiles, fraction above 45 deg;
- mugs: the same per handle direction (toward / sideways / away from the camera, by the truth);
- exact-NOCS ceiling: the solver on ground-truth NOCS at the estimator's sampled pixels: fraction
  within 10 deg / 5 cm; and two counterfactual network outputs (yaw and squeeze removed; true x-z
  with the network's y);
- the network's poses: fraction within 10 deg / 5 cm, and the depth-rescale factor k (median,
  quantiles, fraction rejected by the solver's max_rescale);
- with a yaw-head checkpoint (view-canonical mugs, perception.stereopose.yaw): the figures above
  in the canonical frame, the yaw classifier's error, and 'network_final', the estimator's pose
  (canonical solve turned back by the classifier) against the object's own;
- context (`diagnose_context`, `diagnose_groups`): per object the fraction of its crops' pixels
  that belong to other instances, its visible fraction and its tilt; the estimator's 10 deg / 5 cm,
  NOCS MAE, x-z spread, |yaw| and yaw-classifier error per pose (upright / tipped), occlusion and
  crop-content group.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from studies.harness import evaluated_objects, fmt, object_counts, run_categories
from studies.scene_cache import add_scene_arguments
from studies.stereopose.diagnose_groups import estimator_pose, group_figures, group_lines
from studies.stereopose.diagnose_stats import distribution, fraction
from studies.stereopose.overrides import parse_overrides

SOLVES = ("network", "exact_nocs", "network_unrotated_unsqueezed", "true_xz_network_y", "network_final")
DIRECTIONS = ("toward", "sideways", "away")


def yaw_figures(records: list[dict]) -> dict:
    yaw = [abs(r["yaw_deg"]) for r in records if np.isfinite(r["yaw_deg"])]
    return {"abs_yaw_deg": distribution(yaw), "fraction_above_45deg": fraction(v > 45 for v in yaw),
            "spread_ratio": distribution([r["spread_ratio"] for r in records])}


def summarize_category(records: list[dict], max_rescale: float) -> dict:
    """The printed figures of one category's per-object records."""
    out: dict = {"objects": len(records),
                 "estimator_within_10deg_5cm": fraction(estimator_pose(r)["within_10deg_5cm"] for r in records)}
    for surface in ("front", "back"):
        mae = np.array([r[f"mae_{surface}"] for r in records], float)
        out[f"nocs_mae_{surface}"] = dict(zip("xyz", np.nanmean(mae, axis=0).tolist())) if len(mae) else None
    out.update(yaw_figures(records))
    if records and records[0]["category"] == "mug":
        out["handle"] = {d: {"objects": sum(r["handle_direction"] == d for r in records),
                             **yaw_figures([r for r in records if r["handle_direction"] == d])} for d in DIRECTIONS}
    yaw_errors = [abs(r["yaw_error_deg"]) for r in records if r.get("yaw_error_deg") is not None]
    if yaw_errors:
        visible = [abs(r["yaw_error_deg"]) for r in records
                   if r.get("yaw_error_deg") is not None and r["handle_visible"]]
        out["yaw_classifier"] = {"abs_error_deg": distribution(yaw_errors),
                                 "within_10deg": fraction(v <= 10 for v in yaw_errors),
                                 "handle_visible_within_10deg": fraction(v <= 10 for v in visible),
                                 "handle_visible": len(visible)}
    for name in SOLVES:
        rows = [r[name] for r in records if name in r]
        if not rows and name == "network_final":
            continue
        out[name] = {"objects": len(rows), "solved": fraction(x["solved"] for x in rows),
                     "within_10deg_5cm": fraction(x["within_10deg_5cm"] for x in rows),
                     "rot_deg": distribution([x.get("rot_deg") for x in rows]),
                     "trans_cm": distribution([x.get("trans_cm") for x in rows])}
    k = [r["network"]["rescale"] for r in records if r["network"].get("rescale") is not None]
    out["rescale_k"] = {**distribution(k), "max_rescale": max_rescale,
                        "fraction_rejected": fraction(abs(v - 1.0) > max_rescale for v in k),
                        "rejected": int(sum(abs(v - 1.0) > max_rescale for v in k))}
    reasons: dict[str, int] = {}
    for r in records:
        if not r["network"]["solved"]:
            reasons[r["network"]["reason"]] = reasons.get(r["network"]["reason"], 0) + 1
    out["network"]["failure_reasons"] = reasons
    out["groups"] = group_figures(records)
    return out


def report_lines(category: str, s: dict) -> list[str]:
    """Human-readable lines of one category's summary."""
    lines = [f"== {category}: {s['objects']} objects; the estimator's poses within 10deg/5cm "
             f"{fmt(s['estimator_within_10deg_5cm'], 3)}"]
    for surface in ("front", "back"):
        m = s[f"nocs_mae_{surface}"] or {}
        lines.append(f"  NOCS MAE {surface:5s}  x {fmt(m.get('x'))}  y {fmt(m.get('y'))}  z {fmt(m.get('z'))}")

    def yaw_line(label: str, y: dict) -> str:
        a, sp = y["abs_yaw_deg"], y["spread_ratio"]
        return (f"  {label:22s} spread median {fmt(sp['median'], 2)} (q25 {fmt(sp['q25'], 2)}, q75 {fmt(sp['q75'], 2)})"
                f"  |yaw| median {fmt(a['median'], 1)} deg, > 45 deg {fmt(y['fraction_above_45deg'], 2)}")
    lines.append(yaw_line("x-z (body pixels)", s))
    for d, h in (s.get("handle") or {}).items():
        lines.append(yaw_line(f"handle {d} (n={h['objects']})", h))
    if "yaw_classifier" in s:
        y = s["yaw_classifier"]
        lines.append(f"  yaw classifier |error| median {fmt(y['abs_error_deg']['median'], 1)} deg, within 10 deg "
                     f"{fmt(y['within_10deg'], 2)}; handle visible (n={y['handle_visible']}) within 10 deg "
                     f"{fmt(y['handle_visible_within_10deg'], 2)}")
    for name in (n for n in SOLVES if n in s):
        e = s[name]
        lines.append(f"  {name:29s} within 10deg/5cm {fmt(e['within_10deg_5cm'], 3)}  solved {fmt(e['solved'], 3)}"
                     f"  median rot {fmt(e['rot_deg']['median'], 2)} deg  trans {fmt(e['trans_cm']['median'], 2)} cm"
                     f"  (n={e['objects']})")
    k = s["rescale_k"]
    lines.append(f"  rescale k: median {fmt(k['median'])} (q10 {fmt(k['q10'])}, q25 {fmt(k['q25'])}, q75 {fmt(k['q75'])},"
                 f" q90 {fmt(k['q90'])}); rejected by |k-1| > {k['max_rescale']}: {k['rejected']} of {k['n']}"
                 f" ({fmt(k['fraction_rejected'], 2)})")
    lines.append(f"  network failures: {s['network']['failure_reasons']}")
    return lines + group_lines(s["groups"])


def diagnose_scene(estimator, obs_dict: dict, info: dict, min_pixels: int) -> list[dict]:
    """Records of the evaluated objects of one scene (info with 'maps'), in slot order."""
    from studies.stereopose.diagnose_context import context_record
    from studies.stereopose.diagnose_objects import diagnose_object
    from perception import Observation
    from perception.stereopose.yaw import CANONICAL_CATEGORY

    obs = Observation.from_dict(obs_dict)
    net = estimator.run_network(obs)
    by_slot = {c.slot: b for b, c in enumerate(net.crops)}
    records = []
    for o in evaluated_objects(obs_dict, info, min_pixels):
        if o["slot"] not in by_slot:
            records.append({"category": o["category"], "instance": o["instance"],
                            "skipped": net.failures.get(o["slot"], "no crop")})
            continue
        b = by_slot[o["slot"]]
        data = estimator.correspondences_of(obs, net, b, use_back=True)
        canonical = "yaw_logits" in net.nocs and o["category"] == CANONICAL_CATEGORY
        record = diagnose_object(data, o, info["maps"], replace(estimator.solver_config, score_signals=True),
                                 canonical, estimator.solve_crop(obs, net, b) if canonical else None)
        record.update(context_record(o, net.crops[b].boxes, (obs.instance_mask, obs.instance_mask_right),
                                     obs_dict["T_world_camera"]))
        records.append(record)
    return records


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.stereopose.diagnose", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="StereoPose checkpoint (default: the shipped one)")
    add_scene_arguments(parser, ["mug", "bottle"])
    parser.add_argument("--solver", action="append", default=[], metavar="FIELD=VALUE",
                        help="SolverConfig override (JSON value), e.g. max_rescale=0.5")
    parser.add_argument("--out", type=Path, default=Path("results/stereopose_diagnose/diagnose.json"))
    args = parser.parse_args(argv)
    counts = object_counts(parser, args.objects, args.categories)
    import drjit
    import torch

    from studies.scene_cache import render_choice
    from perception.stereopose.estimator import StereoPoseEstimator

    torch.set_num_threads(args.threads)
    drjit.set_thread_count(args.threads)
    estimator = StereoPoseEstimator(args.checkpoint, device=args.device, solver=parse_overrides(args.solver))
    args.spp, render = render_choice(estimator.checkpoint, args.spp, args.render,
                                     args.render_as == "trained")
    result: dict = {"command": "python -m studies.stereopose.diagnose " + " ".join(argv or sys.argv[1:]),
                    "checkpoint": str(estimator.checkpoint), "split": args.split, "seed": args.seed,
                    "scenes": args.scenes,
                    "solver": {k: v for k, v in vars(estimator.solver_config).items()}}
    return run_categories(args, counts, render, lambda obs, info: diagnose_scene(estimator, obs, info, args.min_pixels),
                          lambda measured: summarize_category(measured, estimator.solver_config.max_rescale),
                          report_lines, result, args.out, "StereoPose diagnosis")


if __name__ == "__main__":
    main()
