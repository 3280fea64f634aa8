"""Per-object measurements of the point-cloud rivals' diagnosis (SPD, SGPA): NOCS against the truth, fit ceilings.

`diagnose_points_object` takes one object's sampled points, the network's NOCS for them and the
ground-truth NOCS of the same points, and returns a JSON-ready record (see
`studies.baselines.diagnose_points`). The truth is what the networks trained on
(`perception.baselines.spd.data`): the front NOCS map at the chosen crop pixels, the crop taken
from the env's full-image map exactly as the estimator crops the exact depth (`truth_in_crop`).
Bottles and cups: the truth is turned to the training targets' canonical yaw (+z toward the camera,
as the crop shards store it) before it is compared with the network; mugs stay in their own frame.
"""
from __future__ import annotations

import numpy as np

from assets import SYMMETRIC
from studies.stereopose.diagnose_objects import BODY_MARGIN, axis_scaled, object_axis
from studies.stereopose.diagnose_stats import (best_fit_yaw, channel_mae, handle_camera_angle_deg, handle_direction,
                                               rotate_xz, spread_ratio_xz, xz_about)
from perception.crops import CropBox, crop_image
from perception.similarity import SimilarityError, extents_from_reconstruction, nocs_pose, ransac_similarity
from perception.stereopose.crop_samples import canonical_yaw, rotate_nocs
from physics.transforms import rot_y

FITS = ("network", "exact_nocs", "network_unrotated_unsqueezed", "true_xz_network_y")
"""The pose fits of a record: the estimator's own, and RANSAC + Umeyama on other NOCS of the same points."""


def truth_in_crop(maps: dict, box: CropBox, crop_size: int, pixels: np.ndarray,
                  slot: int) -> tuple[np.ndarray, np.ndarray]:
    """(true front NOCS (n, 3), valid (n,)) at crop pixels (n, 2) (row, col) of the left crop `box`.

    The maps are cropped like the estimator's depth (nearest pixel); valid: the object is the
    first hit there and its NOCS is set."""
    rows, cols = np.asarray(pixels).T
    q = crop_image(np.asarray(maps["left_front"], np.float32), box, crop_size, True)[rows, cols].astype(np.float64)
    index = crop_image(np.asarray(maps["left_instance"]), box, crop_size, True)[rows, cols]
    return q, (index == slot) & np.any(q != 0, axis=1)


def pose_figures(R: np.ndarray, t: np.ndarray, extents: np.ndarray, scale: float, o: dict, symmetric: bool) -> dict:
    """{solved, rot_deg, trans_cm, within_10deg_5cm, iou3d, iou3d_above_0.5, scale_ratio} of a pose against o."""
    from eval.iou import iou_3d
    from eval.rotation import rotation_error_deg, translation_error_cm

    rot = float(rotation_error_deg(o["R"], R, symmetric))
    trans = float(translation_error_cm(o["t"], t))
    iou = float(iou_3d(o["R"], o["t"], o["extents"], R, t, extents, symmetric))
    return {"solved": True, "rot_deg": rot, "trans_cm": trans, "within_10deg_5cm": bool(rot <= 10 and trans <= 5),
            "iou3d": iou, "iou3d_above_0.5": bool(iou > 0.5),
            "scale_ratio": float(scale / np.linalg.norm(o["extents"]))}


def missed(reason: str) -> dict:
    """The figures of a fit that gave no pose."""
    return {"solved": False, "reason": reason, "within_10deg_5cm": False, "iou3d_above_0.5": False}


def fit_figures(nocs: np.ndarray, points: np.ndarray, o: dict, symmetric: bool, seed: int,
                reconstruction: np.ndarray | None = None) -> dict:
    """RANSAC + Umeyama of NOCS (n, 3) to camera points (n, 3), as the estimator fits, scored against o.

    Extents: the reconstruction (N, 3) times the scale, or (None) the true extents times the scale ratio."""
    try:
        fit = ransac_similarity(nocs, points, np.random.default_rng(seed))
    except SimilarityError as err:
        return missed(str(err))
    R, t, scale = nocs_pose(fit)
    extents = (np.asarray(o["extents"]) * scale / np.linalg.norm(o["extents"]) if reconstruction is None
               else extents_from_reconstruction(reconstruction, scale))
    return {**pose_figures(R, t, extents, scale, o, symmetric), "inlier_ratio": fit.inlier_ratio}


def diagnose_points_object(pred: np.ndarray, truth: np.ndarray, valid: np.ndarray, points: np.ndarray, o: dict,
                           estimate=None, reason: str | None = None, reconstruction: np.ndarray | None = None,
                           seed: int = 0) -> dict:
    """Every per-object figure of the diagnosis.

    pred (n, 3) network NOCS of the n sampled points; truth (n, 3) their object-frame NOCS, valid
    (n,) where it is known; points (n, 3) camera points (m); o: the object's truth (category,
    instance, slot, R, t, extents, handle_visible); estimate: the estimator's `PoseEstimate`
    (extras['scale']) or None with `reason`; reconstruction (N, 3): the network's P + D.
    """
    category = o["category"]
    symmetric = bool(SYMMETRIC[category] or not o["handle_visible"])
    R_y = rot_y(canonical_yaw(o["R"], o["t"])) if SYMMETRIC[category] else np.eye(3)
    valid = np.asarray(valid, bool)
    true = rotate_nocs(np.asarray(truth, np.float64), R_y, valid)  # the frame the network was trained in
    p, q = np.asarray(pred, np.float64)[valid], true[valid]
    axis, radius = object_axis(category, o["instance"])
    body = (np.ones(len(q), bool) if radius is None
            else np.linalg.norm(xz_about(q, axis), axis=1) <= BODY_MARGIN * radius)
    ratio = spread_ratio_xz(p[body], q[body], axis)
    yaw = best_fit_yaw(p[body], q[body], axis)
    rec: dict = {"category": category, "instance": o["instance"], "slot": int(o["slot"]),
                 "handle_visible": bool(o["handle_visible"]), "points": int(len(valid)), "valid_points": int(len(q)),
                 "body_points": int(body.sum()), "mae": channel_mae(p, q).tolist(),
                 "std_pred": (p.std(axis=0) if len(p) else np.full(3, np.nan)).tolist(),
                 "std_true": (q.std(axis=0) if len(q) else np.full(3, np.nan)).tolist(),
                 "spread_ratio": ratio, "yaw_deg": float(np.degrees(yaw))}
    if category == "mug":
        rec.update(handle_angle_deg=handle_camera_angle_deg(o["R"], o["t"]),
                   handle_direction=handle_direction(o["R"], o["t"]))
    if estimate is None:
        rec["network"] = missed(reason or "no estimate")
    else:
        rec["network"] = {**pose_figures(estimate.R, estimate.t, estimate.extents, estimate.extras["scale"], o,
                                         symmetric), "inlier_ratio": estimate.extras.get("inlier_ratio")}
    if len(q) < 5:
        return rec
    x = np.asarray(points, np.float64)[valid]
    rec["exact_nocs"] = fit_figures(np.asarray(truth, np.float64)[valid], x, o, symmetric, seed)
    if np.isfinite(ratio) and ratio > 0:  # the network's NOCS with its yaw and squeeze taken out
        fixed = axis_scaled(rotate_xz(p, yaw, axis), axis, 1.0 / ratio)
        rec["network_unrotated_unsqueezed"] = fit_figures(fixed, x, o, symmetric, seed, reconstruction)
    mixed = p.copy()
    mixed[:, [0, 2]] = q[:, [0, 2]]
    rec["true_xz_network_y"] = fit_figures(mixed, x, o, symmetric, seed, reconstruction)
    return rec
