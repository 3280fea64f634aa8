"""Inputs, outputs and settings of the StereoPose pose solver (paper §III-A; docs/design.md §frames, §solver).

Pixel coordinates are full-image OpenCV coordinates (pixel centres at integers) of the left and
right views of a rectified pair (right = left shifted by +baseline along x, so d = u_l - u_r > 0).
NOCS q lie in [0, 1]^3 with q = x_obj / s + 0.5 and s = ||extents||.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from assets.categories import CATEGORIES

MODES = ("decoupled", "umeyama")


@dataclass(frozen=True)
class SolverConfig:
    """Settings of both solver modes. Pixel tolerances are in sampled-grid pixels: they are
    multiplied by the input's `pixel_scale` (full-image pixels per grid pixel, the crop box size
    over the crop side S), so they stay a fixed fraction of the object's crop at any distance."""

    mode: str = "decoupled"
    """'decoupled' (paper: scale from stereo, R, t by PnP, depth rescale) or 'umeyama'
    (the conventional 3D-3D similarity fit on triangulated points)."""
    match_max_nocs: float = 0.06
    """Largest NOCS distance between mutual nearest neighbours accepted as a cross-view match."""
    epipolar_tol_px: float | None = 3.0
    """Largest |v_l - v_r| (grid px) of a match (rectified rows); None disables the check."""
    subpixel: bool = True
    """Move each right match to where a local affine fit of the right NOCS map equals the left
    point's NOCS (sub-pixel disparity); matches whose fit is ill-posed keep the nearest pixel."""
    subpixel_neighbours: int = 8
    """Right points (nearest in NOCS) used by each local affine fit."""
    min_points: int = 12
    """Fewest finite points per view (front maps) before anything is tried."""
    min_matches: int = 12
    """Fewest triangulated cross-view matches."""
    min_disparity_px: float = 0.5
    """Matches with a smaller disparity (px) are dropped (points at infinity / wrong matches)."""
    max_depth: float = 10.0
    """Triangulated points farther than this (m) are dropped."""
    scale_pairs: int = 3000
    """Random point pairs for the scale (all pairs when there are fewer)."""
    scale_min_nocs: float = 0.25
    """Pairs closer than this in NOCS are not used for the scale ratio (noise in the points
    biases short-pair ratios upward: ||a + n|| > ||a|| on average)."""
    scale_min_pairs: int = 20
    """Fewest usable pairs for a scale."""
    scale_range: tuple[float, float] = (0.02, 1.5)
    """Plausible NOCS scales (m); outside means failure."""
    back_in_stereo: bool = True
    """Use back-view NOCS for cross-view matching, triangulation, scale and depth rescale."""
    back_in_pnp: bool = True
    """Use back-view 2D-3D correspondences in PnP (the paper's back-view ablation)."""
    pnp_reproj_px: float = 5.0
    """RANSAC inlier threshold of PnP (grid px; 5 of a 128 px crop ~ a NOCS error of 0.05)."""
    pnp_iterations: int = 300
    """RANSAC iterations of PnP."""
    pnp_confidence: float = 0.999
    """RANSAC confidence of PnP."""
    min_inlier_ratio: float = 0.15
    """Fewest PnP (or Umeyama) inliers over correspondences before the pose is refused."""
    depth_rescale: bool = True
    """Rescale t along its ray so the matched points' mean depth under the pose equals their
    triangulated mean depth (paper's translation rescale)."""
    rescale_trim: float = 0.1
    """Fraction trimmed at each end of the per-point depth offsets (robust mean)."""
    max_rescale: float = 2.0
    """Largest accepted relative change |k - 1| of t by the rescale. 2.0 was chosen on
    validation scenes of train-split instances by `python -m studies.stereopose.validate`
    (results/stereopose_validation/, docs/decisions.md): where squeezed NOCS make PnP's depth
    short, a tight limit refuses poses that the 3D25 / 3D50 columns count as right, while
    10deg5cm AP does not depend on it."""
    umeyama_iterations: int = 128
    """Most RANSAC iterations of the 3D-3D fit (SPD: 128)."""
    umeyama_sample: int = 5
    """Points per RANSAC sample of the 3D-3D fit (SPD: 5)."""
    umeyama_inlier_factor: float = 0.1
    """Inlier threshold = factor x NOCS diameter x hypothesis scale (SPD: 0.1)."""
    umeyama_min_inlier_ratio: float = 0.1
    """The 3D-3D fit gives up below this inlier ratio (SPD: 0.1)."""
    extents_from: str = "trimmed"
    """'span': s * (max - min) per axis of the shape points (the tight box of the reconstruction);
    'symmetric': s * 2 max |q - 0.5| per axis (SPD's box about the canonical centre); 'trimmed':
    s * the span between the extents_trim and 1 - extents_trim quantiles per axis for the
    axis-symmetric categories, the span for mugs (`solver_geometry.extents_mode_for`).
    'trimmed' at 0.02 was chosen on validation scenes of train instances (`python -m
    studies.stereopose.validate --grid extents_from=span,trimmed --grid extents_trim=0.01,0.02,0.05`,
    results/stereopose_validation_extents): bottle 3D50 AP 60.1 -> 72.4, table mean 69.5 -> 70.7;
    with the span, 41 validation bottles came out 1.12 / 1.30 x as wide as the truth (x / z, median),
    from stray reconstruction points."""
    extents_trim: float = 0.02
    """Quantile cut of 'trimmed' extents (ignored by the other modes)."""
    mug_extents: str = "larger"
    """A mug's box, one of `solver_geometry.MUG_EXTENTS`: 'reconstruction', the box of the
    reconstructed shape (extents_from); 'prior', the box of the category's mean prior at the
    solved scale; 'larger', per axis the larger of the two (the prior always has its handle, which
    a reconstruction that hedges the handle's direction leaves short). 'larger' was chosen on
    validation scenes of train instances (`python -m studies.stereopose.validate --grid
    mug_extents=reconstruction,prior,larger`, results/stereopose_validation_axis_extents_single and
    _mixed): the mug's x extent (the handle's axis) over the truth, median / q10, 0.80 / 0.68 ->
    0.89 / 0.80 on mug-only scenes and 0.83 / 0.70 -> 0.89 / 0.80 on benchmark-like scenes, with
    3D50 AP unchanged (100.0, 86.2); 'prior' alone loses 3D50 (89.8)."""
    axis_refine: str = "none"
    """Decoupled mode: turn PnP's rotation so its axis (NOCS y) agrees with the triangulated
    matches, one of `solver_axis.AXIS_REFINES` ('none': the paper's pipeline, the `stereopose`
    estimator; `stereopose_refined` uses 'umeyama' for bottles, see its REFINED_SOLVER)."""
    axis_refine_max_deg: float = 180.0
    """A refined axis farther than this from PnP's (deg) is not used."""
    axis_refine_categories: str = "bottle+cup+mug"
    """The categories whose axis is refined, joined by '+' (the others keep PnP's)."""
    seed: int = 0
    """Seed of the solver's own generator (pair sampling, Umeyama RANSAC)."""
    score: str = "stereo_yaw"
    """Decoupled mode's confidence score, a name of `perception.stereopose.pose_score.SCORES`,
    chosen on validation scenes of train instances (`python -m studies.stereopose.validate`,
    results/stereopose_validation): for the yaw-head checkpoint the geometric mean of the left and
    right inlier ratios times the yaw classifier's confidence left the smallest 10deg5cm
    recall - AP gap (10.7 points against 13.3 for the PnP inlier ratio; docs/decisions.md).
    Umeyama mode always scores by its inlier ratio."""
    score_signals: bool = False
    """Measure every pose-score signal (pose_score; ~7 ms per object) even when the score does
    not need them (the validation and diagnosis commands do); the PnP inlier ratio is always kept."""
    score_tol_nocs: float = 0.05
    """Triangulated matches within this fraction of the NOCS scale of the posed point count as
    consistent (the `triangulation_inliers` signal)."""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"SolverConfig.mode must be one of {MODES}, got {self.mode!r}")
        from perception.stereopose.solver_geometry import EXTENTS_MODES

        if self.extents_from not in EXTENTS_MODES:
            raise ValueError(f"SolverConfig.extents_from must be one of {EXTENTS_MODES}, got {self.extents_from!r}")
        from perception.stereopose.solver_axis import AXIS_REFINES
        from perception.stereopose.solver_geometry import MUG_EXTENTS

        if self.mug_extents not in MUG_EXTENTS:
            raise ValueError(f"SolverConfig.mug_extents must be one of {MUG_EXTENTS}, got {self.mug_extents!r}")
        if self.axis_refine not in AXIS_REFINES:
            raise ValueError(f"SolverConfig.axis_refine must be one of {AXIS_REFINES}, got {self.axis_refine!r}")
        unknown = sorted(set(self.refined_categories) - set(CATEGORIES))
        if unknown:
            raise ValueError(f"SolverConfig.axis_refine_categories names unknown categories {unknown}; "
                             f"expected some of {', '.join(CATEGORIES)}")
        if not 0.0 <= self.extents_trim < 0.5:
            raise ValueError(f"SolverConfig.extents_trim must be in [0, 0.5), got {self.extents_trim}")
        if self.match_max_nocs <= 0 or self.scale_min_nocs < 0:
            raise ValueError("match_max_nocs must be > 0 and scale_min_nocs >= 0")
        if self.umeyama_sample < 3 or self.min_matches < 3:
            raise ValueError("umeyama_sample and min_matches must be >= 3")
        from perception.stereopose.pose_score import SCORES
        if self.score not in SCORES:
            raise ValueError(f"SolverConfig.score must be one of {', '.join(SCORES)}, got {self.score!r}")
        if not self.score_tol_nocs > 0:
            raise ValueError(f"SolverConfig.score_tol_nocs must be > 0, got {self.score_tol_nocs}")

    @property
    def refined_categories(self) -> tuple[str, ...]:
        """The categories of axis_refine_categories."""
        return tuple(c.strip() for c in self.axis_refine_categories.split("+") if c.strip())


@dataclass
class StereoCorrespondences:
    """One object's sampled pixels in both views with their (predicted) NOCS.

    left_uv (n, 2), right_uv (m, 2): full-image (u, v); left_front (n, 3), right_front (m, 3) and
    optionally left_back / right_back: NOCS at those pixels; K (3, 3) shared intrinsics;
    baseline (m); shape (N, 3): NOCS points of the object's reconstructed shape (the network's
    P'), used for the extents (None: the union of the observed NOCS points); prior (N', 3): the
    category's mean prior in NOCS (SolverConfig.mug_extents; None: not used).
    """

    left_uv: np.ndarray
    right_uv: np.ndarray
    left_front: np.ndarray
    right_front: np.ndarray
    K: np.ndarray
    baseline: float
    category: str
    left_back: np.ndarray | None = None
    right_back: np.ndarray | None = None
    shape: np.ndarray | None = None
    pixel_scale: float = 1.0
    """Full-image pixels per sampled-grid pixel (crop size / S); scales the pixel tolerances."""
    prior: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.category not in CATEGORIES:
            raise ValueError(f"unknown category {self.category!r}; expected one of {', '.join(CATEGORIES)}")
        self.K = np.asarray(self.K, np.float64)
        if self.K.shape != (3, 3):
            raise ValueError(f"K must be (3, 3), got {self.K.shape}")
        self.baseline = float(self.baseline)
        if not np.isfinite(self.baseline) or self.baseline <= 0:
            raise ValueError(f"baseline must be a positive number, got {self.baseline}")
        for view in ("left", "right"):
            uv = np.asarray(getattr(self, f"{view}_uv"), np.float64)
            if uv.ndim != 2 or uv.shape[1] != 2:
                raise ValueError(f"{view}_uv must be (n, 2), got {uv.shape}")
            setattr(self, f"{view}_uv", uv)
            for surface in ("front", "back"):
                name = f"{view}_{surface}"
                q = getattr(self, name)
                if q is None:
                    if surface == "front":
                        raise ValueError(f"{name} is required")
                    continue
                q = np.asarray(q, np.float64)
                if q.shape != (len(uv), 3):
                    raise ValueError(f"{name} must be ({len(uv)}, 3) to match {view}_uv, got {q.shape}")
                setattr(self, name, q)
        self.pixel_scale = float(self.pixel_scale)
        if not np.isfinite(self.pixel_scale) or self.pixel_scale <= 0:
            raise ValueError(f"pixel_scale must be a positive number, got {self.pixel_scale}")
        for name in ("shape", "prior"):
            points = getattr(self, name)
            if points is not None:
                points = np.asarray(points, np.float64)
                if points.ndim != 2 or points.shape[1] != 3:
                    raise ValueError(f"{name} must be (N, 3), got {points.shape}")
                setattr(self, name, points)

    @property
    def has_back(self) -> bool:
        return self.left_back is not None and self.right_back is not None


@dataclass
class PoseSolution:
    """A pose: p = scale * R (q - 0.5) + t maps NOCS to the left camera; extents (3,) in m."""

    R: np.ndarray
    t: np.ndarray
    scale: float
    extents: np.ndarray
    score: float
    """Confidence in [0, 1]: decoupled mode, `SolverConfig.score` of the signals in `info`;
    Umeyama mode, the inlier ratio of its fit."""
    info: dict = field(default_factory=dict)
    """Diagnostics: counts of points, matches, inliers, the rescale factor, stage timings."""


@dataclass
class SolveFailure:
    """No pose for this object; `reason` = "<kind>: <details>" with a stable kind ("too few points",
    "too few matches", "degenerate geometry", "implausible scale", "PnP failed", "3D-3D fit failed",
    "depth rescale failed", "non-finite result", "implausible pose")."""

    reason: str
    info: dict = field(default_factory=dict)
