"""Stereo geometry of the pose solver: triangulation, robust scale, depth rescale, extents.

All functions are pure; camera points are in the left camera frame (OpenCV axes, metres).
"""
from __future__ import annotations

import numpy as np


def triangulate_rectified(uv_left: np.ndarray, uv_right: np.ndarray, K: np.ndarray,
                          baseline: float) -> tuple[np.ndarray, np.ndarray]:
    """Left-camera points (P, 3) of matched full-image pixels and their disparities (P,).

    d = u_l - u_r, Z = fx b / d, and X, Y on the left pixel's ray: X = (u_l - cx) Z / fx,
    Y = (v_l - cy) Z / fy (zero skew assumed). Non-positive disparities give non-finite points.
    """
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    disparity = uv_left[:, 0] - uv_right[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        Z = np.where(disparity > 0, fx * baseline / disparity, np.nan)
    X = (uv_left[:, 0] - cx) * Z / fx
    Y = (uv_left[:, 1] - cy) * Z / fy
    return np.stack([X, Y, Z], axis=1), disparity


def pair_indices(n: int, max_pairs: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j when enumerated): all pairs when there are at most `max_pairs`, else
    `max_pairs` random pairs of distinct points."""
    if n * (n - 1) // 2 <= max_pairs:
        i, j = np.triu_indices(n, k=1)
        return i, j
    i = rng.integers(0, n, max_pairs)
    j = (i + rng.integers(1, n, max_pairs)) % n
    return i, j


def robust_scale(points: np.ndarray, nocs: np.ndarray, rng: np.random.Generator, max_pairs: int,
                 min_nocs_distance: float) -> tuple[float, int]:
    """NOCS scale s = median over point pairs of ||X_i - X_j|| / ||q_i - q_j||.

    points (P, 3) camera points, nocs (P, 3) their NOCS. Pairs closer than `min_nocs_distance`
    in NOCS are skipped (their ratio is dominated by noise). Returns (s, pairs used); s is NaN
    when no pair qualifies.
    """
    i, j = pair_indices(len(points), max_pairs, rng)
    dq = np.linalg.norm(nocs[i] - nocs[j], axis=1)
    use = dq >= max(min_nocs_distance, 1e-9)
    if not use.any():
        return float("nan"), 0
    dx = np.linalg.norm(points[i[use]] - points[j[use]], axis=1)
    return float(np.median(dx / dq[use])), int(use.sum())


def trimmed_mean(values: np.ndarray, trim: float) -> float:
    """Mean of `values` after dropping the `trim` fraction at each end (trim in [0, 0.5))."""
    v = np.sort(np.asarray(values, np.float64))
    cut = int(np.floor(trim * len(v)))
    kept = v[cut:len(v) - cut] if len(v) - 2 * cut > 0 else v
    return float(kept.mean())


def depth_rescale_factor(points: np.ndarray, nocs: np.ndarray, R: np.ndarray, t: np.ndarray, scale: float,
                         trim: float) -> float:
    """k such that t' = k t aligns the pose's depth of the matched points with their triangulated depth.

    The matched NOCS points under the pose lie at z_i = (s R (q_i - 0.5))_z + t_z; their
    triangulated depths are Z_i. Moving the object along the ray of t, t' = k t, chooses
    k t_z = robust mean of (Z_i - (s R (q_i - 0.5))_z), so the (trimmed) mean depth of the same
    points agrees under the pose and by triangulation (paper: rescale t to the mean depth).
    """
    offsets = (scale * (nocs - 0.5) @ R.T)[:, 2]
    target = trimmed_mean(points[:, 2] - offsets, trim)
    return target / t[2]


EXTENTS_MODES = ("span", "symmetric", "trimmed")


def extents_mode_for(category: str, mode: str) -> str:
    """The extents mode used for `category`: 'trimmed' trims only the axis-symmetric categories;
    a mug keeps the span, since its handle is a thin extreme part that a quantile would cut."""
    from assets import SYMMETRIC

    return "span" if mode == "trimmed" and not SYMMETRIC[category] else mode


def shape_extents(shape_nocs: np.ndarray, scale: float, mode: str = "span", trim: float = 0.02) -> np.ndarray:
    """Metric box size (3,) of NOCS shape points (N, 3) at NOCS scale `scale`.

    'span': scale * (max - min) per axis, the tight box of the shape (the definition of
    extents); 'symmetric': scale * 2 max |q - 0.5| per axis, the box about the canonical centre
    that SPD's evaluation uses (larger when the shape is off-centre); 'trimmed': scale times the
    span between the `trim` and 1 - `trim` quantiles per axis (the box without stray points).
    """
    q = shape_nocs[np.all(np.isfinite(shape_nocs), axis=1)]
    if mode == "span":
        size = q.max(axis=0) - q.min(axis=0)
    elif mode == "symmetric":
        size = 2.0 * np.abs(q - 0.5).max(axis=0)
    elif mode == "trimmed":
        if not 0.0 <= trim < 0.5:
            raise ValueError(f"extents trim must be in [0, 0.5), got {trim}")
        size = np.quantile(q, 1.0 - trim, axis=0) - np.quantile(q, trim, axis=0)
    else:
        raise ValueError(f"unknown extents mode {mode!r}; expected one of {EXTENTS_MODES}")
    return scale * size


MUG_EXTENTS = ("reconstruction", "prior", "larger")


def mug_box(extents: np.ndarray, prior: np.ndarray | None, scale: float, choice: str) -> np.ndarray:
    """A mug's extents (3,) from the reconstruction's `extents` and the category mean prior's NOCS
    points (N, 3) at NOCS scale `scale`: `choice` 'reconstruction' keeps `extents`, 'prior' gives the
    prior's span box, 'larger' the per-axis maximum of both; `extents` is kept without a prior."""
    if choice not in MUG_EXTENTS:
        raise ValueError(f"unknown mug extents {choice!r}; expected one of {MUG_EXTENTS}")
    if choice == "reconstruction" or prior is None:
        return extents
    box = shape_extents(prior, scale, "span")
    return box if choice == "prior" else np.maximum(extents, box)


def spread_ratio(points: np.ndarray) -> np.ndarray:
    """Singular values of the centred points (P, D) over the largest one, (D,) descending
    (all zeros for fewer than two distinct points): a flatness / collinearity measure."""
    if len(points) < 2:
        return np.zeros(points.shape[1])
    sv = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if sv[0] <= 0:
        return np.zeros(points.shape[1])
    out = np.zeros(points.shape[1])
    out[:len(sv)] = sv / sv[0]
    return out


def is_rotation(R: np.ndarray, tol: float = 1e-6) -> bool:
    """Whether R (3, 3) is finite, orthonormal (to tol) and proper."""
    return bool(np.all(np.isfinite(R)) and np.abs(R @ R.T - np.eye(3)).max() <= tol and np.linalg.det(R) > 0)
