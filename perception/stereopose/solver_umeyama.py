"""The conventional 3D-3D alternative: similarity transform by RANSAC + Umeyama (REFERENCE.md, SPD).

dst ~ s R src + t with src = q - 0.5 (centred NOCS) and dst = triangulated camera points, so s
is the NOCS scale and t the box centre directly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.stereopose.solver_types import SolverError


@dataclass
class Similarity:
    """dst ~ scale R src + t; `inliers` (n,) bool of the RANSAC consensus set."""

    scale: float
    R: np.ndarray
    t: np.ndarray
    inliers: np.ndarray


def umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity (s, R (3, 3), t (3,)) with dst ~ s R src + t (Umeyama 1991).

    src, dst (n, 3), n >= 3. The reflection fix flips the smallest singular direction when
    det(U) det(V) < 0, so R is always proper. Raises SolverError for (near-)degenerate src.
    """
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    var_s = float((xs**2).sum() / len(src))
    if not np.isfinite(var_s) or var_s < 1e-12:
        raise SolverError("degenerate geometry: source points coincide")
    cov = xd.T @ xs / len(src)
    U, D, Vt = np.linalg.svd(cov)
    signs = np.ones(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        signs[2] = -1.0
    R = U @ np.diag(signs) @ Vt
    s = float((D * signs).sum() / var_s)
    return s, R, mu_d - s * R @ mu_s


def ransac_similarity(src: np.ndarray, dst: np.ndarray, rng: np.random.Generator, iterations: int = 128,
                      sample: int = 5, inlier_factor: float = 0.1, min_inlier_ratio: float = 0.1,
                      confidence: float = 0.99) -> Similarity:
    """RANSAC over `sample`-point Umeyama hypotheses, then Umeyama on the best consensus set.

    Inlier threshold per hypothesis: inlier_factor x (NOCS diameter of src: twice the largest
    distance from its centroid) x hypothesis scale. At most `iterations` hypotheses; stops early
    once `confidence` is reached for the current inlier ratio. Raises SolverError when the best
    ratio stays below `min_inlier_ratio` or the fit is degenerate.
    """
    n = len(src)
    if n < max(sample, 3):
        raise SolverError(f"3D-3D fit failed: too few correspondences ({n} < {max(sample, 3)})")
    diameter = 2.0 * float(np.linalg.norm(src - src.mean(axis=0), axis=1).max())
    if diameter <= 0:
        raise SolverError("degenerate geometry: source points coincide")
    best = np.zeros(n, bool)
    needed, k = iterations, 0
    while k < min(iterations, needed):
        k += 1
        pick = rng.choice(n, size=sample, replace=False)
        try:
            s, R, t = umeyama(src[pick], dst[pick])
        except SolverError:
            continue
        if not np.isfinite(s) or s <= 0:
            continue
        residual = np.linalg.norm(dst - (s * src @ R.T + t), axis=1)
        inliers = residual < inlier_factor * diameter * s
        if inliers.sum() > best.sum():
            best = inliers
            needed = _iterations_needed(float(best.mean()), sample, confidence)
    ratio = float(best.mean())
    if ratio < min_inlier_ratio or best.sum() < 3:
        raise SolverError(f"3D-3D fit failed: RANSAC inlier ratio {ratio:.2f} below {min_inlier_ratio:.2f}")
    s, R, t = umeyama(src[best], dst[best])
    if not (np.isfinite(s) and s > 0 and np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
        raise SolverError("3D-3D fit failed: non-finite or non-positive similarity")
    return Similarity(s, R, t, best)


def _iterations_needed(inlier_ratio: float, sample: int, confidence: float) -> int:
    """RANSAC iterations for `confidence` of one all-inlier sample at `inlier_ratio`."""
    p_good = inlier_ratio**sample
    if p_good >= 1.0:
        return 1
    if p_good <= 0.0:
        return 1 << 30
    return int(np.ceil(np.log(1.0 - confidence) / np.log(1.0 - p_good)))
