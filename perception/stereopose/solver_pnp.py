"""R, t from 2D-3D correspondences: OpenCV PnP + RANSAC, then Levenberg-Marquardt on the inliers.

The 3D points are the object-frame points s (q - 0.5) of the (front and back) NOCS of left
pixels; the 2D points are those left pixels (full-image coordinates, no distortion).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.stereopose.solver_error import SolverError


@dataclass
class PnPResult:
    """Object -> left camera rotation (3, 3), translation (3,), inlier mask (n,), RMS reprojection (px)."""

    R: np.ndarray
    t: np.ndarray
    inliers: np.ndarray
    rms_px: float


def reprojection_errors(object_points: np.ndarray, image_points: np.ndarray, R: np.ndarray, t: np.ndarray,
                        K: np.ndarray) -> np.ndarray:
    """(n,) pixel distances between `image_points` and the projections of R X + t (inf behind the camera)."""
    cam = object_points @ R.T + t
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = (cam @ K.T)[:, :2] / z[:, None]
    err = np.linalg.norm(proj - image_points, axis=1)
    return np.where(z > 1e-9, err, np.inf)


def solve_pnp_ransac(object_points: np.ndarray, image_points: np.ndarray, K: np.ndarray, reproj_px: float,
                     iterations: int, confidence: float, min_inlier_ratio: float) -> PnPResult:
    """Robust PnP (EPnP inside RANSAC, then LM refinement on the inliers).

    object_points (n, 3), image_points (n, 2). Raises SolverError when OpenCV fails, too few
    inliers remain (fewer than 6 or under `min_inlier_ratio`), or the pose is behind the camera.
    """
    n = len(object_points)
    if n < 6:
        raise SolverError(f"PnP failed: too few 2D-3D correspondences ({n} < 6)")
    obj = np.ascontiguousarray(object_points, np.float64).reshape(-1, 1, 3)
    img = np.ascontiguousarray(image_points, np.float64).reshape(-1, 1, 2)
    try:
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            obj, img, K, None, iterationsCount=int(iterations), reprojectionError=float(reproj_px),
            confidence=float(confidence), flags=cv2.SOLVEPNP_EPNP)
    except cv2.error as err:
        raise SolverError(f"PnP failed: OpenCV error ({str(err).strip().splitlines()[-1]})") from None
    if not ok or inliers is None or len(inliers) < 6:
        raise SolverError("PnP failed: RANSAC found no pose with at least 6 inliers")
    mask = np.zeros(n, bool)
    mask[inliers.ravel()] = True
    try:
        rvec, tvec = cv2.solvePnPRefineLM(obj[mask], img[mask], K, None, rvec, tvec)
    except cv2.error as err:
        raise SolverError(f"PnP failed: OpenCV error in the refinement ({str(err).strip().splitlines()[-1]})") from None
    R = cv2.Rodrigues(rvec)[0]
    t = tvec.ravel().astype(np.float64)
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
        raise SolverError("PnP failed: non-finite pose")
    err = reprojection_errors(object_points, image_points, R, t, K)
    mask = err <= reproj_px
    ratio = mask.mean()
    if mask.sum() < 6 or ratio < min_inlier_ratio:
        raise SolverError(f"PnP failed: inlier ratio {ratio:.2f} below {min_inlier_ratio:.2f} ({mask.sum()} of {n})")
    if t[2] <= 0:
        raise SolverError("PnP failed: the object is behind the camera")
    return PnPResult(R, t, mask, float(np.sqrt(np.mean(err[mask] ** 2))))
