"""Box IoU between a ground-truth and a predicted pose, two kinds, always labelled (docs/design.md §iou).

- `3D` (`iou_3d`): the NOCS protocol. Both boxes' 8 corners (±extents/2 in the object frame) go
  to the camera frame; each becomes the axis-aligned box of its corners, taken **per axis** (the
  NOCS/SPD/SGPA code takes min/max over the wrong axis of a 3×8 array, which gives NaN for
  identical boxes away from the origin); IoU of those two boxes. Per axis the corners' min/max are
  t ∓ |R|·extents/2, which is what is computed.
- `oIoU` (`iou_oriented`): the exact IoU of the two oriented boxes (`_intersection_volume`).

Symmetric objects (bottle, cup, mug without a visible handle): the max over the predicted pose
right-multiplied by rotations about y of 2πk/20, k = 0..19, for both kinds. A box is mapped
onto itself by the half turn about its own y axis, so rotations k and k + 10 give the same box
and only k = 0..9 are evaluated (`distinct_symmetry_steps`).

Inputs are batches: R (N, 3, 3), t (N, 3), extents (N, 3) in metres; results are (N,) floats.
"""
from __future__ import annotations

import numpy as np

from common.workers import ordered_map
from physics.transforms import rot_y

SYMMETRY_STEPS = 20
"""The NOCS protocol's number of rotations about y tried for symmetric objects."""

PARALLEL_MIN_PAIRS = 50_000
"""Below this many box pairs `iou_oriented` stays in-process (starting workers costs ~1 s)."""

_CHUNK = 1024
"""Box pairs per vectorised oIoU batch (small batches stay in cache: fastest measured)."""


def _batch(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred):
    arrs = [np.asarray(a, float) for a in (R_gt, t_gt, e_gt, R_pred, t_pred, e_pred)]
    single = arrs[0].ndim == 2
    if single:
        arrs = [a[None] for a in arrs]
    return single, arrs


def aabb_iou(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred) -> np.ndarray:
    """NOCS `3D` IoU of the camera-frame axis-aligned boxes of the two posed boxes (no symmetry)."""
    single, (Ra, ta, ea, Rb, tb, eb) = _batch(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred)
    ha = np.einsum("nij,nj->ni", np.abs(Ra), ea / 2)
    hb = np.einsum("nij,nj->ni", np.abs(Rb), eb / 2)
    lo_a, hi_a, lo_b, hi_b = ta - ha, ta + ha, tb - hb, tb + hb
    inter = np.prod(np.clip(np.minimum(hi_a, hi_b) - np.maximum(lo_a, lo_b), 0.0, None), axis=1)
    union = np.prod(hi_a - lo_a, axis=1) + np.prod(hi_b - lo_b, axis=1) - inter
    iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return iou[0] if single else iou


# The 6 faces of the box [-1, 1]^3 as quads in cyclic order; face j lies on x_k = s with
# k = j // 2, s = +1 for even j and −1 for odd j (the same numbering is used for clip planes).
def _unit_faces() -> np.ndarray:
    faces = np.zeros((6, 4, 3))
    for j in range(6):
        k, s = j // 2, 1.0 - 2.0 * (j % 2)
        u, v = (k + 1) % 3, (k + 2) % 3
        for i, (a, b) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
            faces[j, i, k], faces[j, i, u], faces[j, i, v] = s, a, b
    return faces


_FACES = _unit_faces()
_FACE_AXIS = np.arange(6) // 2
_FACE_SIGN = 1.0 - 2.0 * (np.arange(6) % 2)


def _clip(P, cnt, k, s, h, force_in):
    """Sutherland–Hodgman: clip polygons P (M, W, 3) with `cnt` vertices against s·x_k ≤ h.

    Slots from `cnt` on hold copies of the first vertex, so a vertex's successor is the next
    slot. `force_in` marks polygons that lie in the plane with the same outward sense: they count
    as inside. (Polygons to be dropped have `cnt` 0 already.) Only polygons that straddle the
    plane are recomputed; the array widens when a polygon gains a vertex."""
    M, W, _ = P.shape
    d = s * P[:, :, k] - h[:, None]
    valid = np.arange(W) < cnt[:, None]
    inside = (d <= 0) | force_in[:, None]
    n_in = np.sum(inside & valid, axis=1)
    cnt = np.where(n_in == 0, 0, cnt)
    rows = np.flatnonzero(n_in < cnt)
    if len(rows) == 0:
        return P, cnt
    p, dd, ins, val = P[rows], d[rows], inside[rows], valid[rows]
    nxt = lambda a: np.concatenate([a[:, 1:], a[:, :1]], 1)
    cross = val & (ins != nxt(ins))
    frac = np.where(cross, dd / np.where(cross, dd - nxt(dd), 1.0), 0.0)
    X = p + frac[..., None] * (nxt(p) - p)
    X[:, :, k] = np.where(cross, s * h[rows, None], X[:, :, k])  # exactly on the plane
    m = len(rows)
    out = np.stack([p, X], axis=2).reshape(m, 2 * W, 3)
    mask = np.stack([val & ins, cross], axis=2).reshape(m, 2 * W)
    new_cnt = mask.sum(1)
    width = max(W, int(new_cnt.max()))
    order = np.argsort(~mask, axis=1, kind="stable")[:, :width]
    order = np.where(np.arange(width) < new_cnt[:, None], order, order[:, :1])  # pad with vertex 0
    if width > W:
        P = np.concatenate([P, np.repeat(P[:, :1], width - W, axis=1)], 1)
    P[rows] = np.take_along_axis(out, order[..., None], 1)
    cnt[rows] = new_cnt
    return P, cnt


def _polygon_area(P, cnt) -> np.ndarray:
    """Area of planar polygons P (M, W, 3) with `cnt` vertices (0 below 3), padded with vertex 0."""
    M, W, _ = P.shape
    if W < 3:
        return np.zeros(M)
    Q = P - P[:, :1]                       # padding slots repeat vertex 0: zero vectors
    x, y, z = Q[:, :-1, 0], Q[:, :-1, 1], Q[:, :-1, 2]
    u, v, w = Q[:, 1:, 0], Q[:, 1:, 1], Q[:, 1:, 2]
    a = np.stack([np.sum(y * w - z * v, 1), np.sum(z * u - x * w, 1), np.sum(x * v - y * u, 1)], 1)
    return np.where(cnt >= 3, 0.5 * np.linalg.norm(a, axis=1), 0.0)


def _intersection_volume(Ra, ta, ea, Rb, tb, eb) -> np.ndarray:
    """Exact volume of the intersection of oriented boxes a and b, (N,) pairs.

    The intersection's boundary is (∂a ∩ b) ∪ (a ∩ ∂b). a's 6 faces are clipped against b's 6
    planes (in b's frame) and b's +x, +y, +z faces against a's planes (in a's frame); b's −x,
    −y, −z patches follow from closure (the area vectors of a closed surface sum to zero). The
    divergence theorem then gives V = (1/3) Σ_patches (n·p) · area, origin at b's centre.
    Where a face of a and a face of b lie in one plane (within 1e-9 of the box size) the patch
    is counted once: a's face is kept (same outward sense) or both are dropped (opposite sense:
    the boxes only touch there).
    """
    ha, hb = ea / 2, eb / 2
    R = np.einsum("nji,njk->nik", Rb, Ra)                     # a's axes in b's frame
    t = np.einsum("nji,nj->ni", Rb, ta - tb)                  # a's centre in b's frame
    n = len(R)
    Rt = np.swapaxes(R, 1, 2)
    tt = -np.einsum("nij,nj->ni", Rt, t)
    Va = (_FACES * ha[:, None, None, :]) @ Rt[:, None] + t[:, None, None]          # a's faces in b
    Vb = (_FACES[0::2] * hb[:, None, None, :]) @ R[:, None] + tt[:, None, None]    # b's + faces in a

    # coplanar[n, f, g]: a's face f lies in b's plane g
    dist = _FACE_SIGN * Va[:, :, :, _FACE_AXIS] - hb[:, None, None, _FACE_AXIS]
    tol = 1e-9 * (np.maximum(ha.max(1), hb.max(1)) + np.linalg.norm(t, axis=1))
    coplanar = np.abs(dist).max(axis=2) <= tol[:, None, None]
    # n_f · n_g with a's outward normal s_f R[:, k_f] and b's s_g e_{k_g} (all in b's frame)
    cos = (_FACE_SIGN[:, None] * _FACE_SIGN[None, :]) * R[:, _FACE_AXIS[None, :], _FACE_AXIS[:, None]]
    same = cos > 0

    P = np.concatenate([Va.reshape(n * 6, 4, 3), Vb.reshape(n * 3, 4, 3)])
    h_other = np.concatenate([np.repeat(hb, 6, 0), np.repeat(ha, 3, 0)])
    force = np.concatenate([(coplanar & same).reshape(n * 6, 6), np.zeros((n * 3, 6), bool)])
    drop_b = np.swapaxes(coplanar, 1, 2)                      # [n, g, f]: b's face g lies in a's plane f
    drop = np.concatenate([(coplanar & ~same).reshape(n * 6, 6), drop_b[:, 0::2].reshape(n * 3, 6)])
    cnt = np.where(drop.any(axis=1), 0, 4)
    for g in range(6):
        P, cnt = _clip(P, cnt, _FACE_AXIS[g], _FACE_SIGN[g], h_other[:, _FACE_AXIS[g]], force[:, g])
    area = _polygon_area(P, cnt)
    area_a, area_b_plus = area[:n * 6].reshape(n, 6), area[n * 6:].reshape(n, 3)

    # closure along b's axis k: a_{k+} − a_{k−} + Σ_f area_f (n_f · e_k) = 0; b's −k patch is
    # dropped when it lies in one of a's planes (then that patch is a's and is in the sum)
    flux = np.einsum("nf,nkf->nk", area_a * _FACE_SIGN, R[:, :, _FACE_AXIS])
    area_b_minus = np.where(drop_b[:, 1::2].any(axis=2), 0.0, area_b_plus + flux)
    d_a = _FACE_SIGN * np.einsum("nkf,nk->nf", R[:, :, _FACE_AXIS], t) + ha[:, _FACE_AXIS]
    volume = (np.sum(d_a * area_a, axis=1) + np.sum(hb * (area_b_plus + area_b_minus), axis=1)) / 3.0
    return np.clip(volume, 0.0, np.minimum(np.prod(ea, 1), np.prod(eb, 1)))


def oriented_iou(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred) -> np.ndarray:
    """Exact IoU of the oriented boxes (no symmetry)."""
    single, (Ra, ta, ea, Rb, tb, eb) = _batch(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred)
    vol_a, vol_b = np.prod(ea, 1), np.prod(eb, 1)
    inter = np.zeros(len(Ra))
    # boxes whose bounding spheres are apart do not intersect: skip them
    reach = (np.linalg.norm(ea, axis=1) + np.linalg.norm(eb, axis=1)) / 2
    near = np.flatnonzero(np.linalg.norm(ta - tb, axis=1) < reach)
    for start in range(0, len(near), _CHUNK):
        i = near[start:start + _CHUNK]
        inter[i] = _intersection_volume(Ra[i], ta[i], ea[i], Rb[i], tb[i], eb[i])
    union = vol_a + vol_b - inter
    iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return iou[0] if single else iou


def distinct_symmetry_steps(steps: int = SYMMETRY_STEPS) -> np.ndarray:
    """Angles 2πk/steps that give distinct boxes: k < steps/2 for even `steps` (half-turn symmetry)."""
    k = np.arange(steps // 2 if steps % 2 == 0 else steps)
    return 2.0 * np.pi * k / steps


def _symmetric_max(fn, R_gt, t_gt, e_gt, R_pred, t_pred, e_pred, symmetric, steps):
    single, (Ra, ta, ea, Rb, tb, eb) = _batch(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred)
    sym = np.broadcast_to(np.asarray(symmetric, bool).reshape(-1), (len(Ra),))
    out = fn(Ra, ta, ea, Rb, tb, eb)
    s = np.flatnonzero(sym)
    if len(s):
        angles = distinct_symmetry_steps(steps)[1:]
        K = len(angles)
        Rs = np.einsum("nij,kjl->nkil", Rb[s], rot_y(angles)).reshape(-1, 3, 3)
        rep = lambda a: np.repeat(a[s], K, axis=0)
        best = fn(rep(Ra), rep(ta), rep(ea), Rs, rep(tb), rep(eb)).reshape(len(s), K).max(1)
        out[s] = np.maximum(out[s], best)
    return out[0] if single else out


def iou_3d(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred, symmetric=False, steps: int = SYMMETRY_STEPS) -> np.ndarray:
    """`3D` IoU (NOCS protocol, per axis), maximised over `steps` rotations about y where `symmetric`."""
    return _symmetric_max(aabb_iou, R_gt, t_gt, e_gt, R_pred, t_pred, e_pred, symmetric, steps)


def _oriented_part(args: tuple) -> np.ndarray:
    """`_symmetric_max` of `oriented_iou` over one part of a batch (a worker's job)."""
    return _symmetric_max(oriented_iou, *args)


def iou_oriented(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred, symmetric=False, steps: int = SYMMETRY_STEPS,
                 workers: int = 1) -> np.ndarray:
    """`oIoU`: exact oriented-box IoU, maximised over `steps` rotations about y where `symmetric`.

    `workers` > 1 splits a large batch (≥ `PARALLEL_MIN_PAIRS` box pairs) over that many
    processes; the result is the same up to summation order (~1e-16)."""
    single, arrs = _batch(R_gt, t_gt, e_gt, R_pred, t_pred, e_pred)
    sym = np.broadcast_to(np.asarray(symmetric, bool).reshape(-1), (len(arrs[0]),))
    cost = np.where(sym, len(distinct_symmetry_steps(steps)), 1)
    if workers <= 1 or cost.sum() < PARALLEL_MIN_PAIRS:
        out = _symmetric_max(oriented_iou, *arrs, sym, steps)
    else:
        # contiguous parts of about equal cost (a symmetric record costs one pair per rotation)
        bounds = np.searchsorted(np.cumsum(cost), np.linspace(0, cost.sum(), workers + 1)[1:-1])
        parts = [(*(a[p] for a in arrs), sym[p], steps) for p in np.split(np.arange(len(sym)), bounds)]
        out = np.concatenate(list(ordered_map(_oriented_part, parts, workers)))
    return out[0] if single else out
