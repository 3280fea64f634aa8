"""Pure statistics of the StereoPose diagnosis: how predicted NOCS differ from the truth.

All NOCS arrays are (n, 3) in [0, 1]^3 (docs/design.md §nocs). The x-z statistics work about an *axis*:
the NOCS (x, z) of the object's axis of revolution, (0.5, 0.5) for bottles and cups, offset
toward -x for a mug (its box centre lies between body and handle; `body_axis_nocs`).

- `spread_ratio_xz`: RMS distance of the predicted x-z from the axis over that of the true x-z
  (1 = right size; < 1 = squeezed toward the axis);
- `best_fit_yaw`: the rotation about NOCS y (through the axis) that, applied to the predicted
  x-z, best aligns them with the true x-z in least squares (radians, (-pi, pi]);
- `handle_direction`: where a mug's handle (+x) points relative to the camera.
"""
from __future__ import annotations

import numpy as np

TOWARD_DEG, AWAY_DEG = 45.0, 135.0
"""Handle-to-camera angles (deg) at or below which the handle points toward the camera, at or
above which away; in between it points sideways."""


def channel_mae(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """(3,) mean |pred - true| per NOCS channel (x, y, z) over the rows (NaN for no rows)."""
    pred, true = np.asarray(pred, float), np.asarray(true, float)
    if pred.shape != true.shape or pred.ndim != 2 or pred.shape[1] != 3:
        raise ValueError(f"pred and true must both be (n, 3), got {pred.shape} and {true.shape}")
    if len(pred) == 0:
        return np.full(3, np.nan)
    return np.abs(pred - true).mean(axis=0)


def body_axis_nocs(vertices: np.ndarray, part_labels: np.ndarray, faces: np.ndarray,
                   nocs_scale: float) -> tuple[np.ndarray, float]:
    """NOCS (x, z) of the body's axis of revolution and the body's largest radius in NOCS units.

    vertices (V, 3) canonical frame (m), faces (F, 3), part_labels (F,) 0 = body, 1 = handle.
    The body is a solid of revolution about a vertical line: its x and z ranges are centred on it.
    """
    body = vertices[np.unique(faces[np.asarray(part_labels) == 0])]
    if len(body) == 0:
        raise ValueError("the asset has no body faces (part label 0)")
    lo, hi = body.min(axis=0), body.max(axis=0)
    centre = 0.5 * (lo + hi)
    axis = np.array([centre[0], centre[2]]) / nocs_scale + 0.5
    radius = 0.5 * max(hi[0] - lo[0], hi[2] - lo[2]) / nocs_scale
    return axis, float(radius)


def xz_about(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(n, 2) NOCS (x, z) of q (n, 3) relative to the axis (2,)."""
    return np.asarray(q, float)[:, [0, 2]] - np.asarray(axis, float)


def spread_ratio_xz(pred: np.ndarray, true: np.ndarray, axis: np.ndarray) -> float:
    """RMS x-z distance from the axis of pred over that of true (NaN if the truth has no spread)."""
    p, t = xz_about(pred, axis), xz_about(true, axis)
    true_rms = np.sqrt(np.mean(np.sum(t**2, axis=1))) if len(t) else 0.0
    if true_rms <= 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(p**2, axis=1))) / true_rms)


def rotate_xz(q: np.ndarray, theta: float, axis: np.ndarray) -> np.ndarray:
    """q (n, 3) rotated by theta about the NOCS y line through axis (2,), with the rotation
    matrix [[c, 0, s], [0, 1, 0], [-s, 0, c]] (x' = c x + s z, z' = -s x + c z about the axis)."""
    out = np.array(q, float)
    a = xz_about(q, axis)
    c, s = np.cos(theta), np.sin(theta)
    out[:, 0] = c * a[:, 0] + s * a[:, 1] + axis[0]
    out[:, 2] = -s * a[:, 0] + c * a[:, 1] + axis[1]
    return out


def best_fit_yaw(pred: np.ndarray, true: np.ndarray, axis: np.ndarray) -> float:
    """theta (rad) maximising sum <true_i, rotate_xz(pred, theta)_i> in x-z about the axis.

    The closed-form 2-D Procrustes rotation: theta = atan2(sum(t_x p_z - t_z p_x), sum(t_x p_x + t_z p_z));
    it ignores the spread (a squeezed prediction gives the same angle). NaN for no rows.
    """
    p, t = xz_about(pred, axis), xz_about(true, axis)
    if len(p) == 0:
        return float("nan")
    sin = np.sum(t[:, 0] * p[:, 1] - t[:, 1] * p[:, 0])
    cos = np.sum(t[:, 0] * p[:, 0] + t[:, 1] * p[:, 1])
    return float(np.arctan2(sin, cos))


def handle_camera_angle_deg(R: np.ndarray, t: np.ndarray) -> float:
    """Angle (deg, [0, 180]) between the handle (+x of the object) and the direction from the
    object to the camera, both in the object's x-z plane (0 = the handle points at the camera)."""
    to_camera = np.asarray(R, float).T @ (-np.asarray(t, float))
    return float(np.degrees(np.abs(np.arctan2(to_camera[2], to_camera[0]))))


def handle_direction(R: np.ndarray, t: np.ndarray) -> str:
    """'toward', 'sideways' or 'away': where the mug's handle points relative to the camera."""
    angle = handle_camera_angle_deg(R, t)
    if angle <= TOWARD_DEG:
        return "toward"
    return "away" if angle >= AWAY_DEG else "sideways"


def distribution(values, quantiles: tuple[float, ...] = (0.1, 0.25, 0.5, 0.75, 0.9)) -> dict:
    """{n, mean, q10, q25, median (= q50), q75, q90} of the finite values (None entries when n = 0)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    out: dict = {"n": int(len(v)), "mean": float(v.mean()) if len(v) else None}
    for q in quantiles:
        out[f"q{round(q * 100)}"] = float(np.quantile(v, q)) if len(v) else None
    out["median"] = float(np.median(v)) if len(v) else None
    return out


def fraction(flags) -> float | None:
    """Mean of booleans (None for none)."""
    flags = list(flags)
    return float(np.mean(flags)) if flags else None
