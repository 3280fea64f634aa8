"""Rotation and translation errors between poses, with the symmetry rules of docs/design.md §symmetry, §errors.

All functions take batches: rotations (N, 3, 3), translations (N, 3); a single pose (3, 3) / (3,)
is accepted too and gives a scalar-shaped (0-d) result.

Symmetric case (bottle, cup, or a mug whose handle is not visible): the rotation error is the
angle between the two canonical y axes, R_gt·e_y and R_pred·e_y. Otherwise it is the geodesic
angle arccos(clip((tr(R_gt R_predᵀ) − 1)/2, −1, 1)). Both angles are evaluated as
atan2(sin, cos), which equals the arccos form for rotation matrices but stays accurate near
0° and 180° (identical rotations give exactly 0, not ~1e-6°).
"""
from __future__ import annotations

import numpy as np

from assets.categories import CATEGORIES, SYMMETRIC

E_Y = np.array([0.0, 1.0, 0.0])


def is_symmetric(category, handle_visible) -> np.ndarray:
    """Whether each object is symmetric about its y axis: bottle and cup always, mug when its
    handle is not visible. Accepts a name or an array of names (and matching booleans)."""
    category = np.asarray(category)
    handle_visible = np.asarray(handle_visible, dtype=bool)
    unknown = ~np.isin(category, CATEGORIES)
    if unknown.any():
        raise ValueError(f"unknown category {category[unknown].ravel()[0]!r}; expected one of {', '.join(CATEGORIES)}")
    always = np.isin(category, [c for c in CATEGORIES if SYMMETRIC[c]])
    return always | ((category == "mug") & ~handle_visible)


def _angle(sin, cos) -> np.ndarray:
    return np.degrees(np.arctan2(np.maximum(sin, 0.0), cos))


def geodesic_deg(R_gt, R_pred) -> np.ndarray:
    """Angle (degrees) of the relative rotation R_gt R_predᵀ."""
    M = np.asarray(R_gt, float) @ np.swapaxes(np.asarray(R_pred, float), -1, -2)
    cos = (np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0
    skew = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return _angle(np.linalg.norm(skew, axis=-1) / 2.0, np.clip(cos, -1.0, 1.0))


def y_axis_angle_deg(R_gt, R_pred) -> np.ndarray:
    """Angle (degrees) between the canonical y axes R_gt·e_y and R_pred·e_y."""
    a = np.asarray(R_gt, float)[..., :, 1]
    b = np.asarray(R_pred, float)[..., :, 1]
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return _angle(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def rotation_error_deg(R_gt, R_pred, symmetric) -> np.ndarray:
    """Rotation error in degrees: the y-axis angle where `symmetric`, else the geodesic angle."""
    symmetric = np.asarray(symmetric, dtype=bool)
    return np.where(symmetric, y_axis_angle_deg(R_gt, R_pred), geodesic_deg(R_gt, R_pred))


def translation_error_cm(t_gt, t_pred) -> np.ndarray:
    """‖t_gt − t_pred‖ in centimetres (poses in metres)."""
    return 100.0 * np.linalg.norm(np.asarray(t_gt, float) - np.asarray(t_pred, float), axis=-1)


