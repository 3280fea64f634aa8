"""Similarity transforms between point sets: Umeyama (with the reflection fix) and SPD's RANSAC.

The one implementation for every estimator (SPD and SGPA-style baselines, KeyPose's keypoint fit,
StereoPose's 3D-3D variant); a fit that fails raises `SimilarityError` saying why.

    fit = ransac_similarity(nocs, points, rng)     # points ≈ fit.scale * fit.R @ nocs + fit.t
    R, t, s = nocs_pose(fit)                       # docs/design.md §nocs: p = s R (q - 0.5) + t

RANSAC (SPD's, docs/design.md §rivals): 5-point samples, at most 128 hypotheses (all scored at once), inlier
threshold 0.1 x (NOCS diameter) x (hypothesis scale), give up below 10 % inliers, then Umeyama
on the best hypothesis' inliers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class SimilarityError(ValueError):
    """No usable similarity: too few or degenerate points, or too few RANSAC inliers."""


@dataclass
class SimilarityFit:
    """dst ≈ scale * R @ src + t, with the inliers it was refit on."""

    scale: float
    R: np.ndarray
    t: np.ndarray
    inliers: np.ndarray
    """(n,) bool."""
    hypotheses: int

    @property
    def inlier_ratio(self) -> float:
        return float(self.inliers.mean()) if len(self.inliers) else 0.0


def umeyama_batch(src: np.ndarray, dst: np.ndarray, with_scale: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares similarity per batch item: src, dst (H, k, 3) -> scale (H,), R (H, 3, 3), t (H, 3)
    minimising sum |dst - (s R src + t)|^2 (Umeyama 1991; det(R) = +1 by the reflection fix)."""
    src, dst = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    if src.shape != dst.shape or src.ndim != 3 or src.shape[2] != 3 or src.shape[1] < 2:
        raise ValueError(f"src and dst must be equal (H, k >= 2, 3) arrays, got {src.shape}, {dst.shape}")
    mu_s, mu_d = src.mean(1, keepdims=True), dst.mean(1, keepdims=True)
    a, b = src - mu_s, dst - mu_d
    cov = np.einsum("hki,hkj->hij", b, a) / src.shape[1]
    U, D, Vt = np.linalg.svd(cov)
    sign = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    sign[sign == 0] = 1.0
    S = np.ones((len(src), 3))
    S[:, 2] = sign
    R = np.einsum("hij,hj,hjk->hik", U, S, Vt)
    var_s = (a ** 2).sum(-1).mean(1)
    scale = (D * S).sum(1) / np.maximum(var_s, 1e-300) if with_scale else np.ones(len(src))
    t = mu_d[:, 0] - scale[:, None] * np.einsum("hij,hj->hi", R, mu_s[:, 0])
    return scale, R, t


def umeyama(src: np.ndarray, dst: np.ndarray, with_scale: bool = True) -> tuple[float, np.ndarray, np.ndarray]:
    """(scale, R (3, 3), t (3,)) with dst ≈ scale R src + t for (k, 3) point sets (k >= 2)."""
    s, R, t = umeyama_batch(np.asarray(src)[None], np.asarray(dst)[None], with_scale)
    return float(s[0]), R[0], t[0]


def residuals(src: np.ndarray, dst: np.ndarray, scale: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(H, n) distances |s R src + t - dst| for H hypotheses and n correspondences."""
    mapped = scale[:, None, None] * np.einsum("hij,nj->hni", R, src) + t[:, None, :]
    return np.linalg.norm(mapped - dst[None], axis=-1)


def ransac_similarity(src: np.ndarray, dst: np.ndarray, rng: np.random.Generator, max_hypotheses: int = 128,
                      sample_size: int = 5, threshold_fraction: float = 0.1,
                      min_inlier_ratio: float = 0.1) -> SimilarityFit:
    """Robust similarity src (NOCS, (n, 3)) -> dst (camera, (n, 3)); SimilarityError on failure."""
    src, dst = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    n = len(src)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3:
        raise ValueError(f"src and dst must be equal (n, 3) arrays, got {src.shape}, {dst.shape}")
    if n < sample_size:
        raise SimilarityError(f"3D-3D fit failed: too few correspondences ({n} < {sample_size})")
    diameter = 2.0 * np.linalg.norm(src - src.mean(0), axis=1).max()
    if not np.isfinite(diameter) or diameter <= 0:
        raise SimilarityError("degenerate geometry: source points coincide")
    samples = np.stack([rng.choice(n, sample_size, replace=False) for _ in range(max_hypotheses)])
    scale, R, t = umeyama_batch(src[samples], dst[samples])
    good = np.isfinite(scale) & (scale > 0)
    if not good.any():
        raise SimilarityError("3D-3D fit failed: no hypothesis with a positive scale")
    scale, R, t = scale[good], R[good], t[good]
    inliers = residuals(src, dst, scale, R, t) < (threshold_fraction * diameter * scale)[:, None]
    best = int(np.argmax(inliers.sum(1)))
    chosen = inliers[best]
    if chosen.mean() < min_inlier_ratio or chosen.sum() < 3:
        raise SimilarityError(f"3D-3D fit failed: RANSAC inlier ratio {chosen.mean():.2f} below {min_inlier_ratio:.2f}")
    s, R_fit, t_fit = umeyama(src[chosen], dst[chosen])
    if not np.isfinite(s) or s <= 0:
        raise SimilarityError("3D-3D fit failed: the refit on the inliers gave a non-positive scale")
    return SimilarityFit(s, R_fit, t_fit, chosen, int(good.sum()))


def nocs_pose(fit: SimilarityFit) -> tuple[np.ndarray, np.ndarray, float]:
    """(R, t, s) in the NOCS convention p = s R (q - 0.5) + t from a NOCS -> camera fit."""
    return fit.R, fit.t + fit.scale * fit.R @ np.full(3, 0.5), fit.scale


def extents_from_reconstruction(reconstruction: np.ndarray, scale: float) -> np.ndarray:
    """(3,) box size (m) of a NOCS shape (N, 3) about the NOCS centre: 2 max |q - 0.5| s per axis."""
    return 2.0 * np.abs(np.asarray(reconstruction, np.float64) - 0.5).max(axis=0) * scale
