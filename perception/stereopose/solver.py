"""The StereoPose pose solver (paper §III-A), decoupled as in the paper or as a 3D-3D fit.

    solver = PoseSolver(SolverConfig(mode="decoupled"))
    result = solver(StereoCorrespondences(left_uv, right_uv, left_front, right_front, K, b, "mug",
                                          left_back, right_back, shape=reconstruction))
    if isinstance(result, SolveFailure): print(result.reason)

Decoupled: (1) match left/right pixels with the same NOCS (mutual nearest neighbours, front and
back maps separately, sub-pixel refined, rows checked) and triangulate them from the disparity;
(2) the NOCS scale s is the median ratio of camera-space to NOCS-space distances over many pairs;
(3) R, t by PnP + RANSAC on left pixels <-> s (q - 0.5) from the front and back maps; (4) t is
scaled along its ray so the matched points' mean depth under the pose equals their triangulated
mean depth; the extents are s times the box of the reconstructed shape (a mug's optionally with
the category prior's, `SolverConfig.mug_extents`). Optionally (`SolverConfig.axis_refine`, not
the paper's), R is turned between (3) and (4) so its axis agrees with the triangulated matches
(`solver_axis`). Umeyama mode replaces
(2)-(4) by a RANSAC similarity fit of the triangulated points to their NOCS. Every failure
(too few points or matches, degenerate geometry, PnP failure, an implausible or non-finite
result) gives a `SolveFailure` with a reason instead of a pose.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.stereopose.pose_score import (axis_agreement, pose_score, triangulation_inlier_ratio,
                                              view_inlier_ratio)
from perception.stereopose.solver_axis import align_axis, stereo_y_axis
from perception.stereopose.solver_error import SolverError
from perception.stereopose.solver_geometry import (depth_rescale_factor, extents_mode_for, is_rotation, mug_box,
                                                   robust_scale, shape_extents, spread_ratio, triangulate_rectified)
from perception.stereopose.solver_matching import match_views
from perception.stereopose.solver_pnp import solve_pnp_ransac
from perception.stereopose.solver_types import (PoseSolution, SolveFailure, SolverConfig,
                                                StereoCorrespondences)
from perception.similarity import SimilarityError, ransac_similarity

COLLINEAR = 1e-3
"""A point set whose second singular value is below this fraction of the first is degenerate."""


@dataclass
class Triangulated:
    """Cross-view matches lifted to 3D: left pixels (P, 2), NOCS (P, 3), camera points (P, 3)."""

    uv_left: np.ndarray
    nocs: np.ndarray
    points: np.ndarray
    back: np.ndarray
    """(P,) bool: the match comes from the back maps."""


def finite_rows(*arrays: np.ndarray | None) -> np.ndarray:
    """(n,) bool: rows finite in every given array (None entries are ignored)."""
    present = [a for a in arrays if a is not None]
    return np.all([np.all(np.isfinite(a), axis=1) for a in present], axis=0)


def _surfaces(data: StereoCorrespondences, use_back: bool) -> list[tuple[bool, np.ndarray, np.ndarray]]:
    """(is_back, left NOCS, right NOCS) of the surfaces in use."""
    out = [(False, data.left_front, data.right_front)]
    if use_back and data.has_back:
        out.append((True, data.left_back, data.right_back))
    return out


def check_inputs(data: StereoCorrespondences, config: SolverConfig, info: dict) -> None:
    """Raise SolverError when too few finite points or the left set is degenerate; counts to info."""
    n_left = int(finite_rows(data.left_uv, data.left_front).sum())
    n_right = int(finite_rows(data.right_uv, data.right_front).sum())
    info.update(n_left=n_left, n_right=n_right)
    if min(n_left, n_right) < config.min_points:
        raise SolverError(f"too few points: {n_left} left and {n_right} right finite samples "
                          f"(need {config.min_points} per view)")
    ok = finite_rows(data.left_uv, data.left_front)
    if spread_ratio(data.left_uv[ok])[1] < COLLINEAR:
        raise SolverError("degenerate geometry: the left pixels are (nearly) collinear")
    if spread_ratio(data.left_front[ok])[1] < COLLINEAR:
        raise SolverError("degenerate geometry: the left NOCS points are (nearly) collinear")


def triangulate_matches(data: StereoCorrespondences, config: SolverConfig, info: dict) -> Triangulated:
    """Match every surface in use across the views and triangulate (see the module docstring)."""
    tol_scale = data.pixel_scale
    epipolar = None if config.epipolar_tol_px is None else config.epipolar_tol_px * tol_scale
    parts, raw, refined = [], 0, 0
    for is_back, q_left, q_right in _surfaces(data, config.back_in_stereo):
        lok = np.nonzero(finite_rows(data.left_uv, q_left))[0]
        rok = np.nonzero(finite_rows(data.right_uv, q_right))[0]
        m = match_views(q_left[lok], data.left_uv[lok], q_right[rok], data.right_uv[rok], config.match_max_nocs,
                        epipolar, config.subpixel, config.subpixel_neighbours)
        raw += len(m.left)
        refined += int(m.refined.sum())
        uv_l, q = data.left_uv[lok][m.left], q_left[lok][m.left]
        points, disparity = triangulate_rectified(uv_l, m.right_uv, data.K, data.baseline)
        good = (disparity >= config.min_disparity_px) & np.all(np.isfinite(points), axis=1)
        good &= points[:, 2] <= config.max_depth
        parts.append((uv_l[good], q[good], points[good], np.full(int(good.sum()), is_back)))
    tri = Triangulated(*(np.concatenate([p[i] for p in parts]) for i in range(4)))
    info.update(matches_raw=raw, matches_refined=refined, matches=len(tri.points),
                matches_back=int(tri.back.sum()))
    if len(tri.points) < config.min_matches:
        raise SolverError(f"too few matches: {len(tri.points)} of {raw} cross-view matches have a disparity >= "
                          f"{config.min_disparity_px} px and a plausible depth (need {config.min_matches})")
    if spread_ratio(tri.points)[1] < COLLINEAR:
        raise SolverError("degenerate geometry: the triangulated points are (nearly) collinear")
    return tri


def stereo_scale(tri: Triangulated, config: SolverConfig, info: dict) -> float:
    """The NOCS scale from distance ratios of the triangulated matches (SolverError when unusable)."""
    rng = np.random.default_rng(config.seed)
    s, pairs = robust_scale(tri.points, tri.nocs, rng, config.scale_pairs, config.scale_min_nocs)
    info.update(scale_pairs=pairs)
    if pairs < config.scale_min_pairs:
        raise SolverError(f"degenerate geometry: {pairs} matched pairs are at least {config.scale_min_nocs} apart in "
                          f"NOCS (need {config.scale_min_pairs} for the scale)")
    check_scale(s, config)
    return s


def check_scale(s: float, config: SolverConfig) -> None:
    lo, hi = config.scale_range
    if not np.isfinite(s) or not lo <= s <= hi:
        raise SolverError(f"implausible scale: {s:.4g} m is outside [{lo}, {hi}]")


def pnp_correspondences(data: StereoCorrespondences, config: SolverConfig,
                        view: str = "left") -> tuple[np.ndarray, np.ndarray]:
    """Pixels (n, 2) and centred NOCS q - 0.5 (n, 3) of `view` on the surfaces used by PnP."""
    uv, q = [], []
    view_uv = data.left_uv if view == "left" else data.right_uv
    for _, q_left, q_right in _surfaces(data, config.back_in_pnp):
        q_view = q_left if view == "left" else q_right
        ok = finite_rows(view_uv, q_view)
        uv.append(view_uv[ok])
        q.append(q_view[ok] - 0.5)
    return np.concatenate(uv), np.concatenate(q)


def consistency_signals(data: StereoCorrespondences, config: SolverConfig, tri: Triangulated, R: np.ndarray,
                        t: np.ndarray, s: float) -> dict[str, float]:
    """Left / right reprojection and triangulation inlier ratios of the final pose (see pose_score)."""
    tol = config.pnp_reproj_px * data.pixel_scale
    out = {}
    for view, offset in (("left", 0.0), ("right", data.baseline)):
        uv, centred = pnp_correspondences(data, config, view)
        out[f"{view}_inlier_ratio"] = view_inlier_ratio(uv, centred, R, t, s, data.K, tol, offset)
    out["triangulation_inlier_ratio"] = triangulation_inlier_ratio(tri.points, tri.nocs, R, t, s,
                                                                   config.score_tol_nocs)
    try:  # the rotation the triangulated matches alone give (Umeyama mode's fit) against PnP's
        fit = ransac_similarity(tri.nocs - 0.5, tri.points, np.random.default_rng(config.seed),
                                config.umeyama_iterations, config.umeyama_sample, config.umeyama_inlier_factor,
                                config.umeyama_min_inlier_ratio)
        out["axis_agreement"] = axis_agreement(R, fit.R)
    except SimilarityError:
        out["axis_agreement"] = 0.0
    return out


def finish(R: np.ndarray, t: np.ndarray, s: float, score: float, data: StereoCorrespondences,
           config: SolverConfig, info: dict) -> PoseSolution:
    """Extents from the shape (or the observed NOCS) and the final sanity checks."""
    if data.shape is not None:
        shape = data.shape
    else:
        shape = np.concatenate([q for _, ql, qr in _surfaces(data, True) for q in (ql, qr)])
    extents = shape_extents(shape, s, extents_mode_for(data.category, config.extents_from), config.extents_trim)
    if data.category == "mug":
        extents = mug_box(extents, data.prior, s, config.mug_extents)
    if not (is_rotation(R, 1e-6) and np.all(np.isfinite(t)) and np.all(np.isfinite(extents)) and np.isfinite(score)):
        raise SolverError("non-finite result: the pose or the extents are not finite, or R is improper")
    if np.any(extents <= 0):
        raise SolverError(f"degenerate geometry: non-positive extents {np.round(extents, 4).tolist()}")
    if t[2] <= 0:
        raise SolverError("implausible pose: the object is behind the camera")
    return PoseSolution(R, t, float(s), extents, float(score), info)


def refine_axis(R: np.ndarray, tri: Triangulated, s: float, data: StereoCorrespondences, config: SolverConfig,
                info: dict) -> np.ndarray:
    """R turned so its axis agrees with the triangulated matches (config.axis_refine, `solver_axis`);
    R itself for 'none', another category, no usable axis or a turn above axis_refine_max_deg."""
    if config.axis_refine == "none" or data.category not in config.refined_categories:
        return R
    if config.axis_refine == "stereo_y":
        axis = stereo_y_axis(tri.points, tri.nocs, s)
    else:
        try:
            axis = ransac_similarity(tri.nocs - 0.5, tri.points, np.random.default_rng(config.seed),
                                     config.umeyama_iterations, config.umeyama_sample, config.umeyama_inlier_factor,
                                     config.umeyama_min_inlier_ratio).R[:, 1]
        except SimilarityError:
            axis = None
    refined, turn = align_axis(R, axis)
    used = axis is not None and turn <= config.axis_refine_max_deg
    info.update(axis_turn_deg=turn if axis is not None else None, axis_refined=bool(used))
    return refined if used else R


def solve_decoupled(data: StereoCorrespondences, config: SolverConfig, info: dict | None = None) -> PoseSolution:
    """The paper's pipeline; raises SolverError on failure."""
    info = {} if info is None else info
    check_inputs(data, config, info)
    tri = triangulate_matches(data, config, info)
    s = stereo_scale(tri, config, info)
    uv, centred = pnp_correspondences(data, config)
    tol = config.pnp_reproj_px * data.pixel_scale
    pnp = solve_pnp_ransac(s * centred, uv, data.K, tol, config.pnp_iterations, config.pnp_confidence,
                           config.min_inlier_ratio)
    t = pnp.t
    info.update(pnp_points=len(uv), pnp_inliers=int(pnp.inliers.sum()), pnp_rms_px=pnp.rms_px,
                pnp_inlier_ratio=float(pnp.inliers.mean()))
    R = refine_axis(pnp.R, tri, s, data, config, info)
    if config.depth_rescale:
        k = depth_rescale_factor(tri.points, tri.nocs, R, pnp.t, s, config.rescale_trim)
        info.update(rescale=float(k))
        if not np.isfinite(k) or abs(k - 1.0) > config.max_rescale:
            raise SolverError(f"depth rescale failed: factor {k:.3g} is inconsistent with the PnP pose "
                              f"(|k - 1| > {config.max_rescale})")
        t = k * pnp.t
    if config.score_signals or config.score != "pnp_inliers":
        info.update(consistency_signals(data, config, tri, R, t, s))
    return finish(R, t, s, pose_score(info, config.score), data, config, info)


def solve_umeyama(data: StereoCorrespondences, config: SolverConfig, info: dict | None = None) -> PoseSolution:
    """The conventional alternative: RANSAC + Umeyama of triangulated points to their NOCS."""
    info = {} if info is None else info
    check_inputs(data, config, info)
    tri = triangulate_matches(data, config, info)
    try:
        fit = ransac_similarity(tri.nocs - 0.5, tri.points, np.random.default_rng(config.seed),
                                config.umeyama_iterations, config.umeyama_sample, config.umeyama_inlier_factor,
                                config.umeyama_min_inlier_ratio)
    except SimilarityError as err:
        raise SolverError(str(err)) from None
    check_scale(fit.scale, config)
    info.update(umeyama_inliers=int(fit.inliers.sum()))
    return finish(fit.R, fit.t, fit.scale, float(fit.inliers.mean()), data, config, info)


def solve(data: StereoCorrespondences, config: SolverConfig = SolverConfig()) -> PoseSolution | SolveFailure:
    """The pose of one object, or a SolveFailure with the reason (never a garbage pose)."""
    info: dict = {}
    try:
        if config.mode == "decoupled":
            return solve_decoupled(data, config, info)
        return solve_umeyama(data, config, info)
    except SolverError as err:
        return SolveFailure(str(err), info)
    except np.linalg.LinAlgError as err:
        return SolveFailure(f"degenerate geometry: linear algebra failed ({err})", info)


class PoseSolver:
    """`solve` with a fixed configuration: solver(data) -> PoseSolution | SolveFailure."""

    def __init__(self, config: SolverConfig = SolverConfig()):
        self.config = config

    def __call__(self, data: StereoCorrespondences) -> PoseSolution | SolveFailure:
        return solve(data, self.config)
