"""Small hand-placed scenes for renderer tests (no physics)."""
from __future__ import annotations

import numpy as np

from assets import make_asset
from envs.camera import Intrinsics, StereoRig, look_at
from envs.scene import GlassMaterial, PlacedObject, SceneSpec, sample_environment

Y_UP_TO_Z_UP = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])


def standing(category: str, index: int, x: float, y: float, yaw: float) -> PlacedObject:
    """The test-split asset standing on the table at (x, y), rotated by `yaw` about world z."""
    asset = make_asset(category, "test", index)
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ Y_UP_TO_Z_UP
    T[:3, 3] = (x, y, -asset.vertices[:, 1].min())
    return PlacedObject(asset, T, GlassMaterial(ior=1.5))


def small_rig(width: int = 96, height: int = 72, eye=(0.0, -0.45, 0.35), target=(0.0, 0.0, 0.04)) -> StereoRig:
    """A rig with a 60 degree field of view looking at the table centre."""
    return StereoRig(Intrinsics.from_fov(width, height, 60.0), look_at(np.array(eye), np.array(target)))


def three_object_scene(rig: StereoRig, seed: int = 0) -> SceneSpec:
    objects = (standing("bottle", 0, -0.07, 0.03, 0.3), standing("cup", 1, 0.06, 0.06, 1.0),
               standing("mug", 2, 0.01, -0.06, -0.8))
    return SceneSpec(objects, rig, sample_environment(np.random.default_rng(seed)), seed=seed)
