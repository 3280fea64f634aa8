"""The estimator interface (docs/design.md §estimators): what an estimator sees and what it returns.

Slots: the env's instance masks hold 0 for "no object" and i >= 1 for slot i; the observation's
`category` array is indexed by slot - 1 (−1 marks an empty slot).
"""
from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

from assets.categories import CATEGORIES
from common.errors import CheckpointError  # re-exported: every checkpoint loader raises it


@dataclass(frozen=True)
class Observation:
    """A read-only view of one env observation (left camera = reference, OpenCV axes)."""

    left_rgb: np.ndarray
    """(H, W, 3) uint8."""
    right_rgb: np.ndarray
    """(H, W, 3) uint8, the left camera shifted by +baseline along its x axis."""
    depth: np.ndarray
    """(H, W) float32 raw sensor depth (m) registered to the left camera; 0 = no reading."""
    instance_mask: np.ndarray
    """(H, W) uint8 left-view masks: 0 none, i = slot i."""
    instance_mask_right: np.ndarray
    """(H, W) uint8 right-view masks."""
    category: np.ndarray
    """(K_max,) int64 category id of slot i at index i - 1; −1 = empty."""
    K: np.ndarray
    """(3, 3) intrinsics shared by both views."""
    baseline: float
    """Stereo baseline (m)."""
    T_world_camera: np.ndarray
    """(4, 4) pose of the left camera in the world (z up, table top z = 0)."""
    slot_score: np.ndarray | None = None
    """(K_max,) float64 confidence in [0, 1] of slot i at index i - 1, given by a learned detector
    (the env's `masks="learned"`); None when the masks are the renderer's."""

    @classmethod
    def from_dict(cls, obs: Mapping[str, Any]) -> "Observation":
        """Build from the env's observation dict, checking shapes and dtypes."""
        missing = [k for k in ("left_rgb", "right_rgb", "depth", "instance_mask", "instance_mask_right",
                               "category", "K", "baseline", "T_world_camera") if k not in obs]
        if missing:
            raise ValueError(f"observation lacks {missing}")
        left = np.asarray(obs["left_rgb"])
        if left.ndim != 3 or left.shape[2] != 3 or left.dtype != np.uint8:
            raise ValueError(f"left_rgb must be (H, W, 3) uint8, got {left.shape} {left.dtype}")
        h, w = left.shape[:2]
        for key, shape in (("right_rgb", (h, w, 3)), ("depth", (h, w)), ("instance_mask", (h, w)),
                           ("instance_mask_right", (h, w)), ("K", (3, 3)), ("T_world_camera", (4, 4))):
            if np.shape(obs[key]) != shape:
                raise ValueError(f"{key} must have shape {shape}, got {np.shape(obs[key])}")
        score = obs.get("slot_score")
        if score is not None and np.shape(score) != np.shape(obs["category"]):
            raise ValueError(f"slot_score must have the shape of category {np.shape(obs['category'])}, "
                             f"got {np.shape(score)}")
        return cls(left, np.asarray(obs["right_rgb"]), np.asarray(obs["depth"], np.float32),
                   np.asarray(obs["instance_mask"]), np.asarray(obs["instance_mask_right"]),
                   np.asarray(obs["category"], np.int64), np.asarray(obs["K"], np.float64),
                   _scalar("baseline", obs["baseline"]), np.asarray(obs["T_world_camera"], np.float64),
                   None if score is None else np.asarray(score, np.float64))

    def copy(self) -> "Observation":
        """A deep copy: every array is new, so changes to it never reach the original."""
        return dataclasses.replace(self, **{f.name: np.array(getattr(self, f.name), copy=True)
                                            for f in dataclasses.fields(self)
                                            if f.name != "baseline" and getattr(self, f.name) is not None})

    @property
    def image_size(self) -> tuple[int, int]:
        """(W, H)."""
        return self.left_rgb.shape[1], self.left_rgb.shape[0]

    def slots(self) -> list[tuple[int, str]]:
        """(slot, category name) of every occupied slot, in slot order."""
        return [(i + 1, CATEGORIES[c]) for i, c in enumerate(self.category) if c >= 0]


def _scalar(key: str, value) -> float:
    """A one-element value (shape () or (1,), as the env gives `baseline`) as a float."""
    array = np.asarray(value, np.float64)
    if array.size != 1:
        raise ValueError(f"{key} must hold one value (shape () or (1,)), got shape {array.shape}")
    return float(array.reshape(-1)[0])


@dataclass
class PoseEstimate:
    """One object's estimated pose and size in the left-camera frame.

    `R` (3, 3) and `t` (3,) map the canonical object frame to the camera (t = box centre, m);
    `extents` (3,) is the tight box size (m); `score` ranks detections for AP.
    """

    slot: int
    category: str
    R: np.ndarray
    t: np.ndarray
    extents: np.ndarray
    score: float = 1.0
    extras: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.category not in CATEGORIES:
            raise ValueError(f"unknown category {self.category!r}; expected one of {', '.join(CATEGORIES)}")
        self.R = np.asarray(self.R, np.float64)
        self.t = np.asarray(self.t, np.float64)
        self.extents = np.asarray(self.extents, np.float64)
        for name, value, shape in (("R", self.R, (3, 3)), ("t", self.t, (3,)), ("extents", self.extents, (3,))):
            if value.shape != shape:
                raise ValueError(f"PoseEstimate.{name} must have shape {shape}, got {value.shape}")
        self.score = float(self.score)

    def problems(self) -> list[str]:
        """Why this estimate is unusable (non-finite values, improper rotation, bad size); [] if fine."""
        issues = []
        for name in ("R", "t", "extents"):
            if not np.all(np.isfinite(getattr(self, name))):
                issues.append(f"{name} is not finite")
        if not np.isfinite(self.score):
            issues.append("score is not finite")
        if not issues:
            with np.errstate(all="ignore"):  # huge entries overflow: not a rotation either way
                improper = not np.abs(self.R @ self.R.T - np.eye(3)).max() <= 1e-3 or np.linalg.det(self.R) < 0
            if improper:
                issues.append("R is not a rotation")
            if np.any(self.extents <= 0):
                issues.append("extents are not positive")
        return issues

    @property
    def T(self) -> np.ndarray:
        """(4, 4) object-to-camera transform."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.t
        return T


@runtime_checkable
class EstimatorLike(Protocol):
    """What the benchmark needs of an estimator: a `name` and an `estimate` method.

    Any object with both is accepted (structural typing); `PoseEstimator` is a convenience base.
    Optional attributes, read with defaults: `uses_ground_truth` (False) and `last_failures` ({}).
    """

    name: str

    def estimate(self, obs: Observation) -> list[PoseEstimate]:
        ...


class PoseEstimator(abc.ABC):
    """Estimates the pose of every occupied slot of an observation.

    Subclasses set `name` and implement `estimate`. An estimator may return fewer estimates than
    there are slots (a miss); it says why in `last_failures` ({slot: reason}, reset by every
    `estimate` call), which the benchmark records with the miss. Only estimators with
    `uses_ground_truth = True` (the oracle, privileged baselines) are handed the env's ground
    truth, as `estimate(obs, ground_truth=info)` with the env's info dict (`objects`, and `maps`
    when the env renders ground-truth maps).
    """

    name: str = "estimator"
    uses_ground_truth: bool = False
    last_failures: dict[int, str] = {}
    """Why the last `estimate` call returned nothing for a slot ({slot: reason})."""

    @abc.abstractmethod
    def estimate(self, obs: Observation) -> list[PoseEstimate]:
        """Pose estimates for the observation's occupied slots."""
