"""Grasp planning from a pose estimate: templates posed by the estimate, filtered, ranked.

    grasps = plan_grasps(estimate, obs.T_world_camera, others=[e for e in estimates if e is not estimate])
    action = grasp_to_action(grasps[0])          # (8,) env action

The planner sees only estimates (left-camera frame) and the camera pose, never ground truth.
Ranking (higher is better, weights in `RankingConfig`): top-down-ish approaches (away from the
table and from neighbours), a template family prior (side > rim > handle), a grasp height near the
family's preferred height (close to the centre of mass), an object part well narrower than the
8 cm opening, room between the pads and the object, and room to spare around the approach.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from grasping.action import make_action
from grasping.config import GripperConfig, Workspace
from grasping.filters import FilterConfig, clearance_levels, rejections
from grasping.shapes import object_polytope
from grasping.templates import TemplateConfig, category_templates


class PoseEstimate(Protocol):
    """What the planner reads of an estimate (`perception.PoseEstimate` has it): its slot and
    category, the canonical-to-left-camera pose R (3, 3), t (3,) of a box of size `extents` (3,)
    (m), and `problems()` ([] when usable). Declared here so that grasping does not import
    perception (which imports envs, which imports grasping)."""

    slot: int
    category: str
    R: np.ndarray
    t: np.ndarray
    extents: np.ndarray

    def problems(self) -> list[str]:
        ...


@dataclass(frozen=True)
class RankingConfig:
    """Weights of the grasp score."""

    top_down: float = 1.0
    """Weight of -approach_z (1 = straight down, 0 = horizontal)."""
    kind_bonus: dict = field(default_factory=lambda: {"side": 0.0, "rim": -0.3, "handle": -1.5})
    """Score added per template family."""
    preferred_height: dict = field(default_factory=lambda: {"bottle": 0.3, "cup": 0.5, "mug": 0.5})
    """Preferred TCP height of side grasps (fraction of the box height from the bottom)."""
    height: float = 1.0
    """Penalty per unit of |height - preferred height| (side grasps)."""
    comfortable_width: float = 0.06
    """Object parts wider than this (m) between the fingers are penalised ..."""
    width: float = 0.4
    """... by this much per centimetre."""
    spare: float = 0.3
    """Bonus for opening room between a pad and the object part, full at `full_spare` per side ..."""
    full_spare: float = 0.025
    """... (m): tolerance to position errors across the closing line."""
    clearance_margins: tuple[float, ...] = (0.01, 0.02, 0.04)
    """Extra margins to other objects' boxes; each one kept adds `clearance` / len(margins)."""
    clearance: float = 0.3
    """Bonus for keeping all `clearance_margins`."""


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the planner needs."""

    templates: TemplateConfig = field(default_factory=TemplateConfig)
    filters: FilterConfig = field(default_factory=FilterConfig)
    ranking: RankingConfig = field(default_factory=RankingConfig)
    gripper: GripperConfig = field(default_factory=GripperConfig)
    workspace: Workspace = field(default_factory=Workspace)


@dataclass
class Grasp:
    """A posed, scored grasp candidate."""

    pose: np.ndarray
    """(4, 4) TCP pose in the world (z = approach, x = closing line)."""
    width: float
    """Opening to approach with (m)."""
    score: float
    """Ranking score (higher is better)."""
    kind: str
    """Template family: "side", "rim" or "handle"."""
    slot: int
    """Slot of the estimate it was planned for."""
    category: str


def world_pose(estimate: PoseEstimate, T_world_camera: np.ndarray) -> np.ndarray:
    """(4, 4) world pose of the estimated canonical frame (R projected onto SO(3))."""
    U, _, Vt = np.linalg.svd(estimate.R)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, estimate.t
    return np.asarray(T_world_camera, float) @ T


def _check(estimate: PoseEstimate, T_world_camera) -> np.ndarray:
    problems = estimate.problems()
    if problems:
        raise ValueError(f"estimate for slot {estimate.slot} is unusable: {'; '.join(problems)}")
    T = np.asarray(T_world_camera, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"T_world_camera must be a finite (4, 4) matrix, got shape {T.shape}")
    if abs(np.linalg.det(T[:3, :3]) - 1.0) > 1e-3:
        raise ValueError("T_world_camera's rotation block is not a rotation")
    return T


def plan_grasps(estimate: PoseEstimate, T_world_camera: np.ndarray, others: list[PoseEstimate] = (),
                config: PlannerConfig = PlannerConfig()) -> list[Grasp]:
    """Collision-free grasps of the estimated object, best first ([] when every template is rejected).

    `estimate` and `others` are in the left-camera frame whose world pose is `T_world_camera`;
    `others` are the other objects' estimates (their boxes, or prisms for symmetric ones, are obstacles). ValueError for an
    unusable estimate or camera pose.
    """
    T_wc = _check(estimate, T_world_camera)
    T_wo = world_pose(estimate, T_wc)
    target = object_polytope(estimate.category, T_wo, estimate.extents)
    obstacles = [object_polytope(o.category, world_pose(o, T_wc), o.extents) for o in others if not o.problems()]
    r = config.ranking
    templates = category_templates(estimate.category, estimate.extents, config.templates)
    poses = np.einsum("ij,njk->nik", T_wo, np.stack([t.T_object_tcp for t in templates]))
    widths = np.array([t.width for t in templates])
    keep = [i for i, why in enumerate(rejections(poses, widths, target, obstacles, config.filters, config.gripper,
                                                  config.workspace)) if why is None]
    if not keep:
        return []
    kept = clearance_levels(poses[keep], widths[keep], obstacles, r.clearance_margins, config.gripper,
                            config.filters.pregrasp_distance)
    grasps = []
    for i, levels in zip(keep, kept):
        t, T = templates[i], poses[i]
        score = r.top_down * -T[2, 2] + r.kind_bonus.get(t.kind, 0.0)
        if t.kind == "side":
            score -= r.height * abs(t.height - r.preferred_height[estimate.category])
        score -= r.width * max(0.0, t.object_width - r.comfortable_width) * 100.0
        spare = 0.5 * (t.width - t.object_width)
        score += r.spare * min(1.0, max(0.0, spare) / r.full_spare)
        score += r.clearance * levels / max(1, len(r.clearance_margins))
        grasps.append(Grasp(T, t.width, float(score), t.kind, estimate.slot, estimate.category))
    grasps.sort(key=lambda g: -g.score)  # stable: ties keep template order
    return grasps


def grasp_to_action(grasp: Grasp, dtype=np.float32) -> np.ndarray:
    """(8,) env action of a grasp: TCP position, quaternion x y z w, opening width."""
    return make_action(grasp.pose, grasp.width, dtype)
