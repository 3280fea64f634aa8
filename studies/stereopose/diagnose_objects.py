"""Per-object measurements of the StereoPose diagnosis: network NOCS against the truth, solver ceilings.

`diagnose_object` takes one object of one env scene (with `ground_truth_maps=True`) and the
estimator's network pass, and returns a JSON-ready record (see `studies.stereopose.diagnose`).
Ground-truth NOCS at a sampled pixel (u, v) is the map value at the nearest pixel centre
(round(u), round(v)): exact at that centre, which the ceiling solve uses as its pixel, and at most
half a pixel from the network's sample position for the NOCS error.
Bottles and cups: the truth is turned to the training targets' canonical yaw (+z toward the
camera, `perception.stereopose.crop_samples.canonical_yaw`) before it is compared with the network.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from assets import SYMMETRIC, make_asset, model_points_nocs
from studies.stereopose.diagnose_stats import (
    best_fit_yaw,
    body_axis_nocs,
    channel_mae,
    handle_camera_angle_deg,
    handle_direction,
    rotate_xz,
    spread_ratio_xz,
    xz_about,
)
from perception.stereopose.crop_samples import canonical_yaw, rotate_nocs
from perception.stereopose.solver import solve
from perception.stereopose.solver_types import (
    PoseSolution,
    SolverConfig,
    StereoCorrespondences,
)
from physics.transforms import rot_y

VIEWS, SURFACES = ("left", "right"), ("front", "back")
BODY_MARGIN = 1.02
"""A mug pixel is a body pixel when its true x-z radius about the axis is at most this times the
body's largest radius (the handle lies outside)."""


def asset_of(instance: str):
    """The procedural asset named like 'mug-test-003'."""
    category, split, index = instance.rsplit("-", 2)
    return make_asset(category, split, int(index))


def object_axis(category: str, instance: str) -> tuple[np.ndarray, float | None]:
    """(NOCS x-z of the axis of revolution, body radius or None): the box centre for symmetric categories."""
    if SYMMETRIC[category]:
        return np.array([0.5, 0.5]), None
    a = asset_of(instance)
    return body_axis_nocs(a.vertices, a.part_labels, a.faces, a.nocs_scale)


def truth_at(uv: np.ndarray, maps: dict, view: str, surface: str,
             slot: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nearest pixel centres (n, 2), true NOCS (n, 3), valid (n,)) of full-image positions uv (n, 2).

    Valid: inside the image, the object is the first hit there, and the NOCS is set (back maps
    are 0 where the back ray found nothing)."""
    q_map, index = maps[f"{view}_{surface}"], maps[f"{view}_instance"]
    h, w = index.shape
    pix = np.rint(uv).astype(np.int64)
    inside = (pix[:, 0] >= 0) & (pix[:, 0] < w) & (pix[:, 1] >= 0) & (pix[:, 1] < h)
    u, v = np.clip(pix[:, 0], 0, w - 1), np.clip(pix[:, 1], 0, h - 1)
    q = q_map[v, u].astype(np.float64)
    valid = inside & (index[v, u] == slot) & np.any(q != 0, axis=1)
    return pix.astype(np.float64), q, valid


def pose_errors(solution, o: dict, symmetric: bool) -> dict:
    """{solved, rot_deg, trans_cm, within_10deg_5cm, reason, rescale} of a solve result against object o."""
    from eval.rotation import rotation_error_deg, translation_error_cm

    rescale = solution.info.get("rescale")
    if not isinstance(solution, PoseSolution):
        return {"solved": False, "reason": solution.reason.split(":")[0], "rescale": rescale,
                "within_10deg_5cm": False}
    rot = float(rotation_error_deg(o["R"], solution.R, symmetric))
    trans = float(translation_error_cm(o["t"], solution.t))
    return {"solved": True, "rot_deg": rot, "trans_cm": trans, "within_10deg_5cm": bool(rot <= 10 and trans <= 5),
            "rescale": rescale, "score": solution.score, "signals": {k: solution.info.get(k) for k in (
                "pnp_inlier_ratio", "left_inlier_ratio", "right_inlier_ratio", "triangulation_inlier_ratio",
                "axis_agreement")}}


def with_maps(data: StereoCorrespondences, maps: dict[str, np.ndarray], rows: dict[str, np.ndarray],
              uv: dict[str, np.ndarray] | None = None) -> StereoCorrespondences:
    """`data` with NOCS maps replaced by `maps` ('{view}_{surface}'), rows kept per view, and optionally new pixels."""
    uv = uv or {"left": data.left_uv, "right": data.right_uv}
    return replace(data, left_uv=uv["left"][rows["left"]], right_uv=uv["right"][rows["right"]],
                   **{f"{v}_{s}": maps[f"{v}_{s}"][rows[v]] for v in VIEWS for s in SURFACES})


def diagnose_object(data: StereoCorrespondences, o: dict, maps: dict, config: SolverConfig,
                    canonical: bool = False, final=None) -> dict:
    """Every per-object figure of the diagnosis; `data` is the estimator's solver input (back maps included).

    `canonical`: the network predicts this object's NOCS in the view-canonical frame (bottles and
    cups always; mugs with the yaw head): the truth is turned to it, and the solves on network
    NOCS are scored against the canonical pose. `final`: the estimator's own result (with the yaw
    head, the canonical solve turned back by the classifier's yaw), scored as 'network_final'
    against the object's pose, with the classifier's yaw error.
    """
    category, slot = o["category"], o["slot"]
    symmetric = SYMMETRIC[category] or not o["handle_visible"]
    true_yaw = canonical_yaw(o["R"], o["t"])
    R_y = rot_y(true_yaw) if SYMMETRIC[category] or canonical else np.eye(3)
    o_frame = dict(o, R=o["R"] @ R_y)  # the frame the network's NOCS are in
    axis, radius = object_axis(category, o["instance"])
    pred, true, raw, pixels, valid = {}, {}, {}, {}, {}
    for view in VIEWS:
        uv = getattr(data, f"{view}_uv")
        ok = np.ones(len(uv), bool)
        for surface in SURFACES:
            key = f"{view}_{surface}"
            pixels[view], raw[key], good = truth_at(uv, maps, view, surface, slot)
            true[key] = rotate_nocs(raw[key], R_y, good)
            pred[key] = getattr(data, key)
            ok &= good
        valid[view] = ok
    rec: dict = {"category": category, "instance": o["instance"], "slot": slot,
                 "handle_visible": bool(o["handle_visible"]), "valid_pixels": {v: int(valid[v].sum()) for v in VIEWS}}
    for surface in SURFACES:
        p = np.concatenate([pred[f"{v}_{surface}"][valid[v]] for v in VIEWS])
        t = np.concatenate([true[f"{v}_{surface}"][valid[v]] for v in VIEWS])
        rec[f"mae_{surface}"] = channel_mae(p, t).tolist()
    p_left = np.concatenate([pred[f"left_{s}"][valid["left"]] for s in SURFACES])
    t_left = np.concatenate([true[f"left_{s}"][valid["left"]] for s in SURFACES])
    body = np.ones(len(t_left), bool) if radius is None else (
        np.linalg.norm(xz_about(t_left, axis), axis=1) <= BODY_MARGIN * radius)
    ratio = spread_ratio_xz(p_left[body], t_left[body], axis)
    yaw = best_fit_yaw(p_left[body], t_left[body], axis)
    rec.update(body_pixels=int(body.sum()), spread_ratio=ratio, yaw_deg=float(np.degrees(yaw)))
    if category == "mug":
        rec.update(handle_angle_deg=handle_camera_angle_deg(o["R"], o["t"]),
                   handle_direction=handle_direction(o["R"], o["t"]))
    rec["network"] = pose_errors(solve(data, config), o_frame, symmetric)
    if final is not None:
        rec["network_final"] = pose_errors(final, o, symmetric)
        if "yaw_deg" in final.info:
            error = (final.info["yaw_deg"] - np.degrees(true_yaw) + 180.0) % 360.0 - 180.0
            rec.update(yaw_error_deg=float(error), yaw_confidence=final.info.get("yaw_confidence"))
    exact_shape = model_points_nocs(asset_of(o["instance"]))
    ceiling = replace(with_maps(data, raw, {v: unique_rows(pixels[v], valid[v]) for v in VIEWS}, pixels),
                      shape=exact_shape)
    rec["exact_nocs"] = pose_errors(solve(ceiling, config), o, symmetric)
    # counterfactual network outputs: yaw and squeeze removed; or the true x-z with the network's y
    if np.isfinite(ratio) and ratio > 0:
        fixed = {k: axis_scaled(rotate_xz(pred[k], yaw, axis), axis, 1.0 / ratio) for k in pred}
        rec["network_unrotated_unsqueezed"] = pose_errors(solve(with_maps(data, fixed, valid), config), o_frame,
                                                          symmetric)
    mixed = {}
    for k in pred:
        q = np.array(pred[k])
        q[:, [0, 2]] = true[k][:, [0, 2]]
        mixed[k] = q
    rec["true_xz_network_y"] = pose_errors(solve(with_maps(data, mixed, valid), config), o_frame, symmetric)
    return rec


def unique_rows(pixels: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Sorted indices of the first valid row of each distinct pixel (n, 2)."""
    idx = np.flatnonzero(valid)
    _, first = np.unique(pixels[idx], axis=0, return_index=True)
    return idx[np.sort(first)]


def axis_scaled(q: np.ndarray, axis: np.ndarray, factor: float) -> np.ndarray:
    """q (n, 3) with its x-z scaled by `factor` about the axis (2,)."""
    out = np.array(q, float)
    out[:, [0, 2]] = axis + factor * xz_about(q, axis)
    return out
