"""Confidence scores of a solved StereoPose pose: which signal ranks good poses first.

The AP of the NOCS protocol ranks predictions by `score`; a score that puts correct poses first
closes the gap between AP and recall. The signals are measured under the *final* pose (after the
depth rescale), all in [0, 1]:

- `pnp_inlier_ratio`: PnP RANSAC inliers over left correspondences;
- `left_inlier_ratio` / `right_inlier_ratio`: correspondences of the left / right view whose NOCS
  points, posed by (s, R, t), reproject within the PnP tolerance of their pixel (the right camera
  is the left one moved by +baseline along x, so the right view is an independent check of t);
- `triangulation_inlier_ratio`: triangulated cross-view matches within `tol_nocs * s` (m) of
  where the pose puts their NOCS point (stereo geometry against the PnP pose);
- `rescale`: the depth-rescale factor k (|k - 1| large = PnP and stereo disagree on depth);
- `axis_agreement`: 1 - (angle between the y axes of the PnP rotation and of the RANSAC
  similarity fit of the triangulated matches to their NOCS) / 90 deg, clipped to [0, 1]
  (0 when that fit fails): stereo geometry against PnP on the axis, where most bad poses err;
- `yaw_confidence`: view-canonical mugs only (perception.stereopose.yaw), the yaw classifier's
  probability mass at its decoded yaw; 1 where there is none.

`SCORES` maps a score name to its formula over those signals; `pose_score(signals, name)`.
"""
from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from perception.stereopose.solver_pnp import reprojection_errors


def view_inlier_ratio(uv: np.ndarray, centred_nocs: np.ndarray, R: np.ndarray, t: np.ndarray, scale: float,
                      K: np.ndarray, tol_px: float, camera_offset_x: float = 0.0) -> float:
    """Fraction of pixels uv (n, 2) within tol_px of the projection of s R q + t - (offset, 0, 0).

    centred_nocs (n, 3) = q - 0.5; camera_offset_x = baseline for the right view of a rectified
    pair (0 for the left). 0.0 for an empty set.
    """
    if len(uv) == 0:
        return 0.0
    shift = np.array([camera_offset_x, 0.0, 0.0])
    err = reprojection_errors(scale * centred_nocs, uv, R, t - shift, K)
    return float(np.mean(err <= tol_px))


def triangulation_inlier_ratio(points: np.ndarray, nocs: np.ndarray, R: np.ndarray, t: np.ndarray, scale: float,
                               tol_nocs: float) -> float:
    """Fraction of camera points (P, 3) within tol_nocs * scale (m) of s R (q - 0.5) + t (nocs (P, 3))."""
    if len(points) == 0:
        return 0.0
    posed = scale * (nocs - 0.5) @ R.T + t
    return float(np.mean(np.linalg.norm(points - posed, axis=1) <= tol_nocs * scale))


def axis_agreement(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """1 - angle(R_a e_y, R_b e_y) / 90 deg, clipped to [0, 1] (1: the same symmetry axis)."""
    cos = float(np.clip(np.dot(R_a[:, 1], R_b[:, 1]) / (np.linalg.norm(R_a[:, 1]) * np.linalg.norm(R_b[:, 1])),
                        -1.0, 1.0))
    return float(np.clip(1.0 - np.degrees(np.arccos(cos)) / 90.0, 0.0, 1.0))


def _geometric_mean(a: float, b: float) -> float:
    return float(np.sqrt(max(a, 0.0) * max(b, 0.0)))


def _rescale_agreement(signals: Mapping) -> float:
    """1 - |k - 1| clipped to [0, 1] (1 when no rescale was measured)."""
    k = signals.get("rescale")
    return 1.0 if k is None or not np.isfinite(k) else float(np.clip(1.0 - abs(k - 1.0), 0.0, 1.0))


def _yaw_confidence(signals: Mapping) -> float:
    """The yaw classifier's confidence, 1.0 without one."""
    value = signals.get("yaw_confidence")
    return 1.0 if value is None or not np.isfinite(value) else float(np.clip(value, 0.0, 1.0))


SCORES: dict[str, Callable[[Mapping], float]] = {
    "pnp_inliers": lambda s: float(s["pnp_inlier_ratio"]),
    "right_inliers": lambda s: float(s["right_inlier_ratio"]),
    "stereo_inliers": lambda s: _geometric_mean(s["left_inlier_ratio"], s["right_inlier_ratio"]),
    "triangulation_inliers": lambda s: float(s["triangulation_inlier_ratio"]),
    "stereo_rescale": lambda s: _geometric_mean(s["left_inlier_ratio"], s["right_inlier_ratio"])
    * _rescale_agreement(s),
    "stereo_triangulation": lambda s: _geometric_mean(s["left_inlier_ratio"], s["right_inlier_ratio"])
    * float(s["triangulation_inlier_ratio"]),
    "axis_agreement": lambda s: float(s["axis_agreement"]),
    "pnp_axis": lambda s: float(s["pnp_inlier_ratio"]) * float(s["axis_agreement"]),
    "pnp_yaw": lambda s: float(s["pnp_inlier_ratio"]) * _yaw_confidence(s),
    "stereo_yaw": lambda s: _geometric_mean(s["left_inlier_ratio"], s["right_inlier_ratio"]) * _yaw_confidence(s),
}
"""Score name -> formula over the signals (see the module docstring); every value is in [0, 1]."""


def pose_score(signals: Mapping, name: str) -> float:
    """The score `name` of one pose from its signals (a solver info dict); ValueError for unknown names."""
    if name not in SCORES:
        raise ValueError(f"unknown pose score {name!r}; expected one of {', '.join(SCORES)}")
    return SCORES[name](signals)
