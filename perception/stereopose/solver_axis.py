"""Refining the object's axis (its NOCS y, docs/design.md §nocs) after PnP from the triangulated matches.

PnP fits R to 2D-3D correspondences of one view; the triangulated cross-view matches hold a
second, metric, estimate of where the axis points. Both refinements below keep the object's
centre t and turn R by the smallest rotation that takes its axis R e_y onto the refined one, so
the yaw about the axis is kept (it matters for mugs only):

- 'stereo_y': the axis from the NOCS y alone: s (q_y - 0.5) = a . X + b fitted by least squares
  over the triangulated points X, refitted without the worst `AXIS_TRIM` of the residuals; a / |a|;
- 'umeyama': the y axis of the RANSAC similarity fit of the NOCS to the triangulated points
  (the 3D-3D fit of the umeyama mode).
"""
from __future__ import annotations

import numpy as np

AXIS_REFINES = ("none", "stereo_y", "umeyama")
AXIS_TRIM = 0.2
"""Fraction of the largest residuals left out of the second least-squares fit of 'stereo_y'."""


def minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit vector a onto unit vector b (Rodrigues); the identity
    for a == b; for a == -b, a half turn about an axis perpendicular to a."""
    a, b = np.asarray(a, float) / np.linalg.norm(a), np.asarray(b, float) / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -1.0 + 1e-12:
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def stereo_y_axis(points: np.ndarray, nocs: np.ndarray, scale: float, trim: float = AXIS_TRIM) -> np.ndarray | None:
    """Unit axis direction (3,) in the camera frame from camera points (P, 3) and their NOCS (P, 3):
    the gradient a of the least-squares plane family s (q_y - 0.5) = a . X + b, refitted on the
    (1 - trim) rows with the smallest residuals; None when fewer than 8 points or a is 0."""
    if len(points) < 8:
        return None
    X = np.c_[points - points.mean(axis=0), np.ones(len(points))]
    y = scale * (nocs[:, 1] - 0.5)
    w = np.linalg.lstsq(X, y, rcond=None)[0]
    keep = np.argsort(np.abs(X @ w - y))[:max(8, int(round((1.0 - trim) * len(y))))]
    w = np.linalg.lstsq(X[keep], y[keep], rcond=None)[0]
    norm = np.linalg.norm(w[:3])
    return None if not np.isfinite(norm) or norm <= 0 else w[:3] / norm


def align_axis(R: np.ndarray, axis: np.ndarray | None) -> tuple[np.ndarray, float]:
    """(R turned so its y axis lies on `axis` (sign chosen nearer R's y), the turn in degrees);
    (R, 0) for no axis."""
    if axis is None:
        return R, 0.0
    axis = axis if np.dot(axis, R[:, 1]) >= 0 else -axis
    turn = minimal_rotation(R[:, 1], axis)
    angle = float(np.degrees(np.arccos(np.clip(np.dot(R[:, 1], axis) / np.linalg.norm(axis), -1.0, 1.0))))
    return turn @ R, angle
