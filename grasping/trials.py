"""Oracle grasp trials for the calibration: random scenes, a camera, (noisy) oracle poses, one grasp.

This is the one place in `grasping/` that reads ground truth, on purpose: the calibration measures
how well grasps planned from the true pose (and from the true pose plus noise of an exact size)
succeed. Poses go through the camera frame exactly as an estimator's would.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from assets import CATEGORIES, DEFAULT_COUNTS, GlassAsset, make_asset
from envs.physics import PhysicsWorld
from envs.physics_transforms import invert
from grasping.execution import GraspExecutor
from grasping.planner import PlannerConfig, grasp_to_action, plan_grasps
from perception.oracle import OracleEstimator


@dataclass(frozen=True)
class NoiseLevel:
    """Pose noise of an exact size: a translation of `translation` m in a random direction and a
    rotation of `rotation_deg` about a random axis."""

    translation: float
    rotation_deg: float

    @property
    def label(self) -> str:
        """"0" or e.g. "5mm/5deg"."""
        if self.translation == 0 and self.rotation_deg == 0:
            return "0"
        return f"{self.translation * 1000:g}mm/{self.rotation_deg:g}deg"


_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


def parse_noise(text: str) -> NoiseLevel:
    """"0", "5mm/5deg", "1cm/10deg", "0.02m/20deg" -> NoiseLevel; ValueError otherwise."""
    if text.strip() == "0":
        return NoiseLevel(0.0, 0.0)
    match = re.fullmatch(r"\s*([0-9.]+)(mm|cm|m)/([0-9.]+)deg\s*", text)
    if not match:
        raise ValueError(f"noise {text!r} must look like 0, 5mm/5deg, 1cm/10deg or 0.02m/20deg")
    return NoiseLevel(float(match[1]) * _UNITS[match[2]], float(match[3]))


@dataclass(frozen=True)
class TrialSceneConfig:
    """Random calibration scenes."""

    split: str = "test"
    """Instance split the objects come from."""
    num_objects: tuple[int, int] = (3, 5)
    """Range (inclusive) of objects per scene; the first is of the category under test."""
    camera_distance: tuple[float, float] = (0.45, 0.75)
    """Eye distance to the table centre (m)."""
    camera_elevation_deg: tuple[float, float] = (30.0, 65.0)
    """Camera elevation above the table plane."""


def sample_assets(category: str, rng: np.random.Generator, config: TrialSceneConfig) -> list[GlassAsset]:
    """Scene objects: one of `category`, then random ones of any category (same split)."""
    count = DEFAULT_COUNTS[config.split]
    n = int(rng.integers(config.num_objects[0], config.num_objects[1] + 1))
    assets = [make_asset(category, config.split, int(rng.integers(count)))]
    for _ in range(n - 1):
        assets.append(make_asset(CATEGORIES[int(rng.integers(len(CATEGORIES)))], config.split, int(rng.integers(count))))
    return assets


def sample_camera(rng: np.random.Generator, config: TrialSceneConfig) -> np.ndarray:
    """(4, 4) OpenCV-convention left-camera pose looking at the table centre from a random side."""
    distance = rng.uniform(*config.camera_distance)
    elevation = np.deg2rad(rng.uniform(*config.camera_elevation_deg))
    azimuth = rng.uniform(0, 2 * np.pi)
    eye = distance * np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                               np.sin(elevation)])
    z = -eye / np.linalg.norm(eye)
    x = np.cross([0.0, 0.0, -1.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, eye
    return T


def ground_truth(world: PhysicsWorld, T_world_camera: np.ndarray) -> list[dict]:
    """Env-style ground truth of every object: slot (index + 1), category, R, t (camera frame), extents."""
    T_cw = invert(T_world_camera)
    out = []
    for i in world.active_indices():
        T = T_cw @ world.object_pose(i)
        asset = world.asset(i)
        out.append({"slot": i + 1, "category": asset.category, "R": T[:3, :3], "t": T[:3, 3],
                    "extents": asset.extents})
    return out


@dataclass
class TrialOutcome:
    """One calibration grasp."""

    success: bool
    reason: str | None
    """None on success; a `FAILURE_REASONS` entry, "no_grasp" (every template rejected) or
    "wrong_object" (another object was lifted)."""
    kind: str | None
    """Template family of the executed grasp."""
    candidates: int
    """Grasps that passed the filters."""
    wall_time: float
    """Seconds of the grasp attempt."""
    detail: str = ""
    """The attempt's failure specifics."""


def run_trial(executor: GraspExecutor, target: int, T_world_camera: np.ndarray, truth: list[dict],
              noise: NoiseLevel, seed: int, planner: PlannerConfig = PlannerConfig()) -> TrialOutcome:
    """Plan from (noisy) oracle estimates of every object and try the best grasp of `target` as a trial."""
    oracle = OracleEstimator(noise.rotation_deg, noise.translation, seed=seed)
    estimates = oracle.estimate(None, truth)
    mine = next(e for e in estimates if e.slot == target + 1)
    others = [e for e in estimates if e.slot != target + 1]
    grasps = plan_grasps(mine, T_world_camera, others, planner)
    if not grasps:
        return TrialOutcome(False, "no_grasp", None, 0, 0.0)
    result = executor.trial(grasp_to_action(grasps[0]))
    if result.success and result.object_index != target:
        return TrialOutcome(False, "wrong_object", grasps[0].kind, len(grasps), result.wall_time,
                            f"lifted object {result.object_index}")
    return TrialOutcome(result.success, result.reason, grasps[0].kind, len(grasps), result.wall_time, result.detail)
