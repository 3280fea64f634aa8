"""Full frames for depth completion: a random scene, its active-stereo depth, exact depth, masks.

Scenes are sampled like the env's (instances of the split dropped and settled in PyBullet, random
glass, table, backdrop, lights and rig), rendered at the sensor's resolution (the sensor's
failures depend on it) and stored downsampled: RGB by area, depths and masks by the nearest
source pixel (depths are never averaged across edges). Frame i is a pure function of (seed, i).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from assets import CATEGORIES
from envs.camera import Intrinsics
from envs.renderer import exposure_gain
from envs.scene_sampler import compose_scene, sample_assets
from envs.textures import linear_to_srgb8
from perception.stereopose.preprocess import nearest_source_index
from perception.training.scenes import SceneShardConfig


@dataclass(frozen=True)
class FrameConfig(SceneShardConfig):
    """What to render (the shared scene settings) and how to store it."""

    scenes_per_shard: int = 32
    """Frames per shard file."""
    out_width: int = 320
    """Stored width (DFNet's input, TransCG: 320 x 240)."""
    out_height: int = 240
    """Stored height."""
    max_objects: int = 8
    """Slots of the per-frame category array (the renderer's object capacity)."""

    def __post_init__(self) -> None:
        if self.width % self.out_width or self.height % self.out_height:
            raise ValueError(f"the stored size {self.out_width}x{self.out_height} must divide the render size "
                             f"{self.width}x{self.height}")
        if self.width // self.out_width != self.height // self.out_height:
            raise ValueError("the downsampling factor must be the same along both axes")


def downsampled_intrinsics(K: np.ndarray, factor: int) -> np.ndarray:
    """K of an image downsampled by an integer factor (pixel centres at integers, area mapping):
    u' = (u + 0.5) / f − 0.5."""
    out = np.array(K, np.float64)
    out[0, 0] /= factor
    out[1, 1] /= factor
    out[0, 2] = (K[0, 2] + 0.5) / factor - 0.5
    out[1, 2] = (K[1, 2] + 0.5) / factor - 0.5
    return out


def downsample_nearest(image: np.ndarray, out_height: int, out_width: int) -> np.ndarray:
    """(H, W[, C]) -> (out_height, out_width[, C]) by the source pixel containing each target centre."""
    rows = nearest_source_index(image.shape[0], out_height)
    cols = nearest_source_index(image.shape[1], out_width)
    return image[np.ix_(rows, cols)]


def downsample_frame(rgb: np.ndarray, raw: np.ndarray, gt: np.ndarray, mask: np.ndarray, K: np.ndarray,
                     out_width: int, out_height: int) -> dict[str, np.ndarray]:
    """Stored arrays of one frame: RGB by area, depths and mask by nearest pixel, K rescaled."""
    factor = rgb.shape[1] // out_width
    if rgb.shape[1] != factor * out_width or rgb.shape[0] != factor * out_height:
        raise ValueError(f"{rgb.shape[1]}x{rgb.shape[0]} is not an integer multiple of {out_width}x{out_height}")
    small_rgb = rgb if factor == 1 else cv2.resize(rgb, (out_width, out_height), interpolation=cv2.INTER_AREA)
    return {"rgb": small_rgb, "raw_depth": downsample_nearest(raw, out_height, out_width).astype(np.float32),
            "gt_depth": downsample_nearest(gt, out_height, out_width).astype(np.float32),
            "instance_mask": downsample_nearest(mask, out_height, out_width).astype(np.uint8),
            "K": downsampled_intrinsics(K, factor).astype(np.float32)}


class FrameWorker:
    """Renders frames; one per process (owns a PyBullet world and an active-stereo renderer)."""

    def __init__(self, config: FrameConfig, backend: str | None = None):
        from physics.world import PhysicsWorld
        from envs.renderer import StereoRenderer

        self.config = config
        self.world = PhysicsWorld()
        self.renderer = StereoRenderer(config.render_config(max_objects=config.max_objects),
                                       sensor="active_stereo", backend=backend)
        self.intrinsics = Intrinsics(config.width, config.height, config.fx)

    def frame(self, index: int) -> dict[str, np.ndarray]:
        """The stored arrays of frame `index` (deterministic in (config.seed, index))."""
        c = self.config
        rng = np.random.default_rng([c.seed, index])
        sampling = c.sampling()
        assets = sample_assets(rng, sampling)
        self.world.reset(assets, rng)
        poses = [self.world.object_pose(i) for i in range(len(assets))]
        spec = compose_scene(rng, assets, poses, self.intrinsics, sampling)
        raw, left = self.renderer.render_sensor_only(spec)      # loads the scene, IR pair + SGBM
        scene = self.renderer.scene
        scene.set_lighting("rgb")
        linear = self.renderer.rgb_view(spec.rig.T_world_left, int(spec.seed) % (2**31))
        rgb = linear_to_srgb8(linear * exposure_gain(linear))
        frame = downsample_frame(rgb, raw, left.depth, left.instance_mask, spec.rig.intrinsics.K,
                                 c.out_width, c.out_height)
        category = np.full(c.max_objects, -1, np.int64)
        for k, obj in enumerate(spec.objects):
            category[k] = CATEGORIES.index(obj.asset.category)
        frame.update(category=category, scene=np.int64(index))
        return frame

    def close(self) -> None:
        self.world.close()
