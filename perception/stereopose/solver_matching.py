"""Cross-view matching of pixels with the same NOCS (paper Fig. 2a), with sub-pixel refinement.

A left pixel and a right pixel match when their NOCS are mutual nearest neighbours within a
distance bound. Because both views are sampled on pixel grids, the nearest right pixel is up to
half a grid step away from the true counterpart; `refine_right_positions` moves it to where a
local affine model of the right NOCS map, q(u, v) ~ q0 + J (u - u_nn, v - v_nn), equals the left
NOCS, which makes the disparity (and so the depth) sub-pixel accurate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class Matches:
    """Index pairs into the left and right point sets, with the right position to triangulate."""

    left: np.ndarray
    """(P,) int indices into the left points."""
    right: np.ndarray
    """(P,) int indices into the right points (the nearest neighbour)."""
    right_uv: np.ndarray
    """(P, 2) right pixel positions (refined when sub-pixel refinement succeeded)."""
    nocs_distance: np.ndarray
    """(P,) NOCS distance of the mutual nearest neighbours."""
    refined: np.ndarray
    """(P,) bool: the right position comes from the affine fit."""


def mutual_nearest(q_left: np.ndarray, q_right: np.ndarray, max_distance: float,
                   tree_right: cKDTree | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mutual nearest neighbours in NOCS space: (left idx (P,), right idx (P,), distance (P,)).

    A pair (i, j) is kept when j is i's nearest right point, i is j's nearest left point and
    their distance is at most `max_distance`.
    """
    if len(q_left) == 0 or len(q_right) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    tree_right = tree_right if tree_right is not None else cKDTree(q_right)
    dist_lr, j = tree_right.query(q_left, k=1)
    _, i_back = cKDTree(q_left).query(q_right, k=1)
    left = np.arange(len(q_left))
    keep = (i_back[j] == left) & (dist_lr <= max_distance)
    return left[keep], j[keep].astype(np.int64), dist_lr[keep]


def refine_right_positions(q_target: np.ndarray, nearest: np.ndarray, q_right: np.ndarray,
                           uv_right: np.ndarray, tree_right: cKDTree, neighbours: int = 8
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Sub-pixel right positions whose affine-interpolated NOCS equal `q_target`.

    q_target (P, 3): the left points' NOCS; nearest (P,): their matched right indices;
    q_right (m, 3), uv_right (m, 2): the right points. For each match the `neighbours` right
    points nearest to q_target in NOCS are fitted by q = q0 + J (uv - uv_nn) (least squares);
    then uv = uv_nn + argmin ||q0 + J du - q_target||. Returns (uv (P, 2), ok (P,) bool); where
    the fit is ill-posed, the step leaves the neighbourhood, or it does not reduce the NOCS
    residual, uv stays at the nearest pixel and ok is False.
    """
    P = len(q_target)
    uv = uv_right[nearest].copy()
    k = min(neighbours, len(q_right))
    if P == 0 or k < 4:
        return uv, np.zeros(P, bool)
    _, idx = tree_right.query(q_target, k=k)
    offsets = uv_right[idx] - uv[:, None, :]                     # (P, k, 2)
    radius = np.linalg.norm(offsets, axis=2).max(axis=1)          # (P,)
    unit = np.maximum(radius, 1e-9)[:, None, None]
    design = np.concatenate([offsets / unit, np.ones((P, k, 1))], axis=2)   # (P, k, 3)
    gram = design.transpose(0, 2, 1) @ design                     # (P, 3, 3)
    rhs = design.transpose(0, 2, 1) @ q_right[idx]                # (P, 3, 3)
    well_posed = np.linalg.det(gram) > 1e-6 * k**3
    gram[~well_posed] = np.eye(3)
    coeff = np.linalg.solve(gram, rhs)                            # rows: dq/du', dq/dv', q0
    J = coeff[:, :2, :].transpose(0, 2, 1)                         # (P, 3, 2)
    q0 = coeff[:, 2, :]
    normal = J.transpose(0, 2, 1) @ J                              # (P, 2, 2)
    det = np.linalg.det(normal)
    jac_ok = det > 1e-4 * np.maximum(np.einsum("pii->p", normal), 1e-30) ** 2
    normal[~jac_ok] = np.eye(2)
    step = np.linalg.solve(normal, (J.transpose(0, 2, 1) @ (q_target - q0)[:, :, None]))[:, :, 0]
    new_uv = uv + step * unit[:, :, 0]
    residual_new = np.linalg.norm(q0 + (J @ step[:, :, None])[:, :, 0] - q_target, axis=1)
    residual_old = np.linalg.norm(q_right[nearest] - q_target, axis=1)
    ok = (well_posed & jac_ok & np.all(np.isfinite(new_uv), axis=1)
          & (np.linalg.norm(step, axis=1) <= 1.0) & (residual_new <= residual_old + 1e-12))
    uv[ok] = new_uv[ok]
    return uv, ok


def match_views(q_left: np.ndarray, uv_left: np.ndarray, q_right: np.ndarray, uv_right: np.ndarray,
                max_distance: float, epipolar_tol: float | None, subpixel: bool = True,
                neighbours: int = 8) -> Matches:
    """Mutual-nearest-neighbour matches of one surface (front or back) of the two views.

    With `subpixel` the right positions are refined (see `refine_right_positions`); with an
    `epipolar_tol` (px) matches whose rows differ by more are dropped (rectified pair).
    """
    tree = cKDTree(q_right) if len(q_right) else None
    left, right, dist = mutual_nearest(q_left, q_right, max_distance, tree)
    if subpixel and len(left):
        uv_r, refined = refine_right_positions(q_left[left], right, q_right, uv_right, tree, neighbours)
    else:
        uv_r, refined = uv_right[right].copy(), np.zeros(len(left), bool)
    keep = np.ones(len(left), bool)
    if epipolar_tol is not None:
        keep = np.abs(uv_left[left, 1] - uv_r[:, 1]) <= epipolar_tol
    return Matches(left[keep], right[keep], uv_r[keep], dist[keep], refined[keep])
