"""KeyPose's pose confidence: the signals of one keypoint fit and the scores ranked by AP.

Signals (per object, means over the category's keypoints):
- `fit_rms_m`: RMS residual (m) of the similarity fit of the mean keypoints;
- `heatmap_spread_px`: sqrt of the heatmap's spatial variance, in full-image pixels;
- `disparity_spread_px`: sqrt of the disparity map's variance under the heatmap (full-image px);
- `keypoint_sigma_m`: the 3D keypoint uncertainty these two imply at the keypoint's depth Z
  (lateral Z sigma_uv / fx, depth Z sigma_D / D, combined in quadrature), metres.

Each score maps its signal to (0, 1], higher = more confident. The default is chosen on
validation scenes of train instances (`python -m studies.baselines.validate_keypose`).
"""
from __future__ import annotations

import numpy as np

KEYPOSE_SCORES = ("fit_rms", "heatmap_spread", "disparity_spread", "keypoint_sigma", "keypoint_sigma_fit")
"""The candidate scores, in the validation's tie-break order."""


def keypose_signals(points: np.ndarray, fit_rms_m: float, spread_px2: np.ndarray, disparity_spread_px2: np.ndarray,
                    full_disparity_px: np.ndarray, fx: float) -> dict[str, float]:
    """The signals of one fit: points (k, 3) camera keypoints (m); spreads (k,) variances in
    full-image px^2; full_disparity_px (k,) > 0; fx (px)."""
    sigma_uv = np.sqrt(np.maximum(np.asarray(spread_px2, np.float64), 0.0))
    sigma_d = np.sqrt(np.maximum(np.asarray(disparity_spread_px2, np.float64), 0.0))
    z = np.asarray(points, np.float64)[:, 2]
    lateral, depth = z * sigma_uv / fx, z * sigma_d / np.asarray(full_disparity_px, np.float64)
    return {"fit_rms_m": float(fit_rms_m), "heatmap_spread_px": float(sigma_uv.mean()),
            "disparity_spread_px": float(sigma_d.mean()),
            "keypoint_sigma_m": float(np.sqrt(lateral ** 2 + depth ** 2).mean())}


def keypose_score(signals: dict[str, float], score: str) -> float:
    """Score `score` (one of KEYPOSE_SCORES) from `signals`; ValueError for an unknown name."""
    if score == "fit_rms":
        return 1.0 / (1.0 + 100.0 * signals["fit_rms_m"])
    if score == "heatmap_spread":
        return 1.0 / (1.0 + signals["heatmap_spread_px"])
    if score == "disparity_spread":
        return 1.0 / (1.0 + signals["disparity_spread_px"])
    if score == "keypoint_sigma":
        return 1.0 / (1.0 + 100.0 * signals["keypoint_sigma_m"])
    if score == "keypoint_sigma_fit":
        return 1.0 / (1.0 + 100.0 * (signals["keypoint_sigma_m"] + signals["fit_rms_m"]))
    raise ValueError(f"unknown KeyPose score {score!r}; one of {KEYPOSE_SCORES}")
