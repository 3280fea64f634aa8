"""Random scenes: which glass objects, where physics puts them, how they look, where the rig is.

One generator drives everything, so a seed fixes the scene (docs/design.md §randomness).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from assets import CATEGORIES, DEFAULT_COUNTS, GlassAsset, check_category, make_asset
from assets.categories import check_split
from envs.camera import CameraSampling, Intrinsics, StereoRig, project, sample_camera_pose
from envs.scene import (AppearanceSampling, PlacedObject, SceneSpec, sample_environment, sample_material)


@dataclass(frozen=True)
class SceneSampling:
    """What a random scene may contain."""

    categories: tuple[str, ...] = CATEGORIES
    """Categories drawn from, each object's uniformly; one listed twice is drawn twice as often."""
    split: str = "train"
    """"train" or "test": disjoint procedural instances."""
    num_objects: tuple[int, int] = (1, 4)
    """Inclusive range of the number of objects."""
    instances: int | None = None
    """Instances per category to draw from (default: the split's default count)."""
    baseline: float = 0.12
    """RGB stereo baseline (m)."""
    camera: CameraSampling = field(default_factory=CameraSampling)
    appearance: AppearanceSampling = field(default_factory=AppearanceSampling)
    image_margin: float = 0.02
    """Every object's box centre must project at least this fraction of the width inside the image."""
    camera_attempts: int = 50

    def __post_init__(self) -> None:
        for c in self.categories:
            check_category(c)
        check_split(self.split)
        lo, hi = self.num_objects
        if not 1 <= lo <= hi:
            raise ValueError(f"num_objects must satisfy 1 <= lo <= hi, got {self.num_objects}")


def sample_assets(rng: np.random.Generator, sampling: SceneSampling) -> list[GlassAsset]:
    """Random instances of the split: a category per object, then an instance of it."""
    count = sampling.instances or DEFAULT_COUNTS[sampling.split]
    n = int(rng.integers(sampling.num_objects[0], sampling.num_objects[1] + 1))
    categories = rng.choice(len(sampling.categories), size=n)
    return [make_asset(sampling.categories[c], sampling.split, int(rng.integers(count))) for c in categories]


def sample_rig(rng: np.random.Generator, intrinsics: Intrinsics, poses: list[np.ndarray],
               sampling: SceneSampling) -> StereoRig:
    """A rig around the objects' centroid that keeps every object centre inside both images."""
    centres = np.array([T[:3, 3] for T in poses])
    centroid = centres.mean(0) * np.array([1.0, 1.0, 0.0])
    margin = sampling.image_margin * intrinsics.width
    rig = None
    for _ in range(sampling.camera_attempts):
        rig = StereoRig(intrinsics, sample_camera_pose(rng, centroid, sampling.camera), sampling.baseline)
        if all(_inside(intrinsics, T_wc, centres, margin) for T_wc in (rig.T_world_left, rig.T_world_right)):
            return rig
    return rig


def _inside(intrinsics: Intrinsics, T_world_camera: np.ndarray, points: np.ndarray, margin: float) -> bool:
    T_cw = np.linalg.inv(T_world_camera)
    if np.any(points @ T_cw[:3, :3].T[:, 2] + T_cw[2, 3] <= 0.05):
        return False
    uv = project(intrinsics.K, T_cw, points)
    return bool(np.all((uv[:, 0] > margin) & (uv[:, 0] < intrinsics.width - margin)
                       & (uv[:, 1] > margin) & (uv[:, 1] < intrinsics.height - margin)))


def compose_scene(rng: np.random.Generator, assets: list[GlassAsset], poses: list[np.ndarray],
                  intrinsics: Intrinsics, sampling: SceneSampling) -> SceneSpec:
    """A `SceneSpec` for objects at given world poses: materials, environment, rig, render seed."""
    objects = tuple(PlacedObject(a, T, sample_material(rng, sampling.appearance)) for a, T in zip(assets, poses))
    rig = sample_rig(rng, intrinsics, poses, sampling)
    environment = sample_environment(rng, sampling.appearance)
    return SceneSpec(objects, rig, environment, seed=int(rng.integers(2**31)))
