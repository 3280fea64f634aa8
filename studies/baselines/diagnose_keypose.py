"""Why KeyPose misses where it misses: its keypoints against the truth, split into image and depth.

    python -m studies.baselines.diagnose_keypose --split test --categories bottle mug --objects 60 \
        [--checkpoint assets/checkpoints/keypose] [--seed 0] [--threads 1] \
        [--out results/keypose_diagnose/keypose.json]

Scenes as `studies.baselines.diagnose_points` takes them (env scenes of one category at a time,
cached, rendered as the checkpoint was trained unless --render-as env). The network runs as the
registered `keypose` estimator does (`network_pass` then `fit`). The true keypoints are the
instance's (`perception.baselines.keypose.keypoints`) under the true pose, projected into the same stereo
crops (for cups, the rim ordering closest to the network's). Per category, printed and written to
JSON with every per-object record:

- keypoint image error (full-image px) and disparity error (full-image px; signed mean = bias),
  the full disparity itself, and the 3D keypoint error split into depth (z) and lateral (x, y);
- four pose fits, each scored like Table I (within 10 deg / 5 cm, 3D IoU > 0.5, rotation and
  translation error): the estimator's ('network'); the network's (u, v) with the true disparity
  ('true_disparity'); the true (u, v) with the network's disparity ('true_uv'); both true
  ('true_keypoints': the ceiling of fitting the category's mean keypoints).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from assets import CATEGORIES, SYMMETRIC
from studies.baselines.diagnose_points_object import missed, pose_figures
from studies.harness import evaluated_objects, fmt, object_counts, run_categories, skipped_record
from studies.stereopose.diagnose_stats import distribution, fraction
from studies.scene_cache import add_scene_arguments

FITS = ("network", "true_disparity", "true_uv", "true_keypoints")
"""The pose fits of a record (see the module docstring)."""


def true_crop_keypoints(o: dict, K: np.ndarray, baseline: float, box_l: np.ndarray,
                        box_r: np.ndarray, crop_size: int, uv_pred: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                         np.ndarray]:
    """(camera points (k, 3), crop uv (k, 2), crop disparity (k,)) of the object's true keypoints,
    relabelled (cups' rim) to the ordering nearest the network's uv (k, 2)."""
    from perception.baselines.keypose.keypoints import cyclic_orderings, keypoints_of
    from perception.baselines.keypose.stereo_keypoints import project_to_crops

    category, split, index = o["instance"].rsplit("-", 2)   # e.g. 'mug-test-003'
    P = keypoints_of(category, split, int(index)) @ np.asarray(o["R"]).T + np.asarray(o["t"])
    uv, disparity = project_to_crops(P, K, baseline, box_l, box_r, crop_size)
    order = min(cyclic_orderings(category), key=lambda idx: float(np.abs(uv[idx] - uv_pred).sum()))
    return P[order], uv[order].astype(np.float64), disparity[order].astype(np.float64)


def diagnose_keypose_object(estimator, o: dict, box_l: np.ndarray, box_r: np.ndarray, uv: np.ndarray,
                            disparity: np.ndarray, K: np.ndarray, baseline: float) -> dict:
    """Every per-object figure: network keypoints uv (K_max, 2) and disparity (K_max,) in crop px."""
    category = o["category"]
    count = int(estimator.counts[CATEGORIES.index(category)])
    s = estimator.config.model.crop_size
    uv, disparity = uv[:count], disparity[:count]
    P_true, uv_true, d_true = true_crop_keypoints(o, K, baseline, box_l, box_r, s, uv)
    scale = float(box_l[2]) / s
    rec: dict = {"category": category, "instance": o["instance"], "slot": int(o["slot"]),
                 "image_error_px": (np.linalg.norm(uv - uv_true, axis=1) * scale).tolist(),
                 "disparity_error_px": ((disparity - d_true) * scale).tolist(),
                 "full_disparity_px": (float(box_l[0] - box_r[0]) + d_true * scale).tolist(),
                 "depth_m": P_true[:, 2].tolist()}
    symmetric = bool(SYMMETRIC[category] or not o["handle_visible"])
    for name, (u, d) in zip(FITS, ((uv, disparity), (uv, d_true), (uv_true, disparity), (uv_true, d_true))):
        estimate = estimator.fit(category, int(o["slot"]), box_l, box_r, u, d, K, baseline)
        if estimate is None:
            rec[name] = missed(estimator.last_failures.get(int(o["slot"]), "no estimate"))
            continue
        rec[name] = pose_figures(estimate.R, estimate.t, estimate.extents, estimate.extras["scale"], o, symmetric)
        if name == "network":
            error = estimate.extras["keypoints_camera"] - P_true
            rec["keypoint_error_depth_cm"] = (100 * np.abs(error[:, 2])).tolist()
            rec["keypoint_error_lateral_cm"] = (100 * np.linalg.norm(error[:, :2], axis=1)).tolist()
    return rec


def diagnose_scene(estimator, obs_dict: dict, info: dict, min_pixels: int) -> list[dict]:
    """Records of the evaluated objects of one scene, in slot order."""
    from perception import Observation

    obs = Observation.from_dict(obs_dict)
    estimator.last_failures = {}
    net = estimator.network_pass(obs)
    row = {slot: k for k, (slot, *_rest) in enumerate(net.objects)}
    records = []
    for o in evaluated_objects(obs_dict, info, min_pixels):
        slot = o["slot"]
        if slot not in row:
            records.append(skipped_record(o, estimator.last_failures))
            continue
        k = row[slot]
        _, _, box_l, box_r = net.objects[k]
        records.append(diagnose_keypose_object(estimator, o, box_l, box_r, net.uv[k], net.disparity[k],
                                               obs.K, float(obs.baseline)))
    return records


def pooled(records: list[dict], key: str, signed: bool = False) -> dict:
    """Distribution of one per-keypoint figure pooled over objects (absolute values unless signed)."""
    values = np.concatenate([np.asarray(r[key], float) for r in records if key in r] or [np.zeros(0)])
    return distribution(values if signed else np.abs(values))


def summarize_category(records: list[dict]) -> dict:
    """The printed figures of one category's measured records."""
    out: dict = {"objects": len(records)}
    for key in ("image_error_px", "disparity_error_px", "full_disparity_px", "keypoint_error_depth_cm",
                "keypoint_error_lateral_cm"):
        out[key] = pooled(records, key)
    out["disparity_error_signed_px"] = pooled(records, "disparity_error_px", signed=True)
    for name in FITS:
        rows = [r[name] for r in records]
        out[name] = {"within_10deg_5cm": fraction(x["within_10deg_5cm"] for x in rows),
                     "iou3d_above_0.5": fraction(x["iou3d_above_0.5"] for x in rows),
                     "solved": fraction(x["solved"] for x in rows),
                     **{k: distribution([x.get(k) for x in rows]) for k in ("rot_deg", "trans_cm")}}
    return out


def report_lines(category: str, s: dict) -> list[str]:
    """Human-readable lines of one category's summary."""
    def dist(d: dict, digits: int = 2) -> str:
        return f"median {fmt(d['median'], digits)} (q75 {fmt(d['q75'], digits)}, q90 {fmt(d['q90'], digits)})"

    b = s["disparity_error_signed_px"]
    lines = [f"== {category}: {s['objects']} objects ({s.get('skipped', 0)} skipped)",
             f"  keypoint image error    {dist(s['image_error_px'])} px",
             f"  disparity |error|       {dist(s['disparity_error_px'])} px; signed mean {fmt(b['mean'], 2)} px;"
             f" true disparity median {fmt(s['full_disparity_px']['median'], 1)} px",
             f"  3D keypoint error       depth {dist(s['keypoint_error_depth_cm'])} cm;"
             f" lateral {dist(s['keypoint_error_lateral_cm'])} cm"]
    for name in FITS:
        e = s[name]
        lines.append(f"  {name:15s} 10deg/5cm {fmt(e['within_10deg_5cm'])}  3D50 {fmt(e['iou3d_above_0.5'])}"
                     f"  rot median {fmt(e['rot_deg']['median'], 1)} (q75 {fmt(e['rot_deg']['q75'], 1)}) deg"
                     f"  trans median {fmt(e['trans_cm']['median'], 2)} cm  solved {fmt(e['solved'])}")
    return lines


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.baselines.diagnose_keypose", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped KeyPose checkpoint")
    add_scene_arguments(parser, ["bottle", "mug"])
    parser.add_argument("--out", type=Path, default=Path("results/keypose_diagnose/keypose.json"))
    args = parser.parse_args(argv)
    counts = object_counts(parser, args.objects, args.categories)
    import drjit
    import torch

    from studies.scene_cache import render_choice
    from perception.baselines.keypose.estimator import KEYPOSE_CHECKPOINT, KeyPoseEstimator

    torch.set_num_threads(args.threads)
    drjit.set_thread_count(args.threads)
    checkpoint = args.checkpoint or KEYPOSE_CHECKPOINT
    estimator = KeyPoseEstimator(checkpoint, device=args.device)
    args.spp, render = render_choice(checkpoint, args.spp, args.render, args.render_as == "trained")
    result: dict = {"command": "python -m studies.baselines.diagnose_keypose " + " ".join(argv or sys.argv[1:]),
                    "checkpoint": str(checkpoint), "split": args.split, "seed": args.seed,
                    "trained_render_settings": estimator.trained_render_settings}
    return run_categories(args, counts, render, lambda obs, info: diagnose_scene(estimator, obs, info, args.min_pixels),
                          summarize_category, report_lines, result, args.out, "KeyPose diagnosis")


if __name__ == "__main__":
    main()
