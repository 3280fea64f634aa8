"""Training data for StereoPose: rendered scenes cut into per-object stereo crop samples.

Each scene (one generator seeded by (seed, scene index), so any worker makes the same scene) is
sampled like the env's: instances of the split dropped and settled in PyBullet, random glass,
table, backdrop, lights and rig. For every object visible in both views (at least `min_pixels`
first-hit pixels each) a sample holds left/right crops sharing rows and scale, their masks and
the exact front/back NOCS at the crop pixel centres (ray cast, not resampled), the pose, extents,
crop boxes, intrinsics and the instance's model points — the `stereopose-shards-v1` format —
plus `left_depth` (S, S) float32, the exact z-depth of the first surface at the left crop's pixel
centres (0 = nothing hit), which the RGB-D baselines train on.

Symmetric categories (bottle, cup): the pose's yaw about the object's y axis is canonicalised so
the object's +z axis faces the left camera (as far as a rotation about y allows), and the NOCS
targets and model points are rotated to match, so equal views give equal targets.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from assets import CATEGORIES, SYMMETRIC, model_points_nocs
from envs.camera import Intrinsics
from envs.gt_maps import truth_at_pixels, view_truth
from envs.renderer import exposure_gain
from envs.scene_sampler import compose_scene, sample_assets
from envs.textures import linear_to_srgb8
from perception.crops import crop_image, stereo_boxes
from perception.stereopose.shards import NOCS_DIVISOR
from perception.training.scenes import SceneShardConfig
from physics.transforms import rot_y


@dataclass(frozen=True)
class DatagenConfig(SceneShardConfig):
    """What to render (the shared scene settings) and how to cut it into object crops."""

    crop_size: int = 128
    """Side S of the stored crops (px)."""
    min_pixels: int = 150
    """An object needs this many first-hit pixels in each view to become a sample."""
    margin: tuple[float, float] = (1.15, 1.45)
    """Range of the crop side over the object's extent (augmentation; the estimator uses 1.25)."""
    shift: float = 0.06
    """Largest crop-centre shift, as a fraction of the side."""


def canonical_yaw(R: np.ndarray, t: np.ndarray) -> float:
    """Yaw about the object's y axis that turns its +z toward the camera (object at R, t)."""
    to_camera = R.T @ (-np.asarray(t) / np.linalg.norm(t))
    return float(np.arctan2(to_camera[0], to_camera[2]))


def rotate_nocs(q: np.ndarray, R_y: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """NOCS (N, 3) expressed in the frame rotated by R_y about the NOCS centre; 0 stays 0 off `valid`."""
    out = np.zeros_like(q)
    out[valid] = (q[valid] - 0.5) @ R_y + 0.5  # (R_y^T (q - 0.5))^T
    return out


COMPILE_PX = 100_000
"""Pixels' worth of path tracing one render-kernel compile costs (measured: a new crop window took
1.2-1.6 s more than a repeated one, which traced 160 x 160 px at 4 spp in 0.31 s, on 2 loaded cores)."""


def window_of(box, width: int, height: int) -> tuple[int, int, int, int] | None:
    """Integer pixel window (x0, y0, w, h) covering a crop box (plus a pixel), clipped to the image."""
    x0, y0 = max(int(np.floor(box.u0)) - 1, 0), max(int(np.floor(box.v0)) - 1, 0)
    x1 = min(int(np.ceil(box.u0 + box.size)) + 2, width)
    y1 = min(int(np.ceil(box.v0 + box.size)) + 2, height)
    return (x0, y0, x1 - x0, y1 - y0) if x1 > x0 and y1 > y0 else None


Window = tuple[int, int, int, int]


def _union(a: Window, b: Window) -> Window:
    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
    return (x0, y0, max(a[0] + a[2], b[0] + b[2]) - x0, max(a[1] + a[3], b[1] + b[3]) - y0)


def plan_windows(windows: list[tuple[Window, int]], compile_px: float = COMPILE_PX) -> list[tuple[Window, set[int]]]:
    """Render passes covering `windows` ((x0, y0, w, h), view): [(window, views rendered over it)].

    A window's pixel offset and size are constants of the compiled render kernel, so every
    distinct window costs a kernel compile (about `compile_px` pixels' worth of tracing; the
    camera pose is not a constant, so both views share one). Pairs are merged into their bounding
    window, most saving first, while a merge lowers the cost sum(compile_px + |views| * area).
    """
    passes = [(w, {v}) for w, v in windows]

    def cost(window: Window, views: set[int]) -> float:
        return compile_px + len(views) * window[2] * window[3]
    while len(passes) > 1:
        best, pair = 0.0, None
        for i in range(len(passes)):
            for j in range(i + 1, len(passes)):
                merged = (_union(passes[i][0], passes[j][0]), passes[i][1] | passes[j][1])
                saving = cost(*passes[i]) + cost(*passes[j]) - cost(*merged)
                if saving > best:
                    best, pair = saving, (i, j, merged)
        if pair is None:
            break
        i, j, merged = pair
        passes = [p for k, p in enumerate(passes) if k not in (i, j)] + [merged]
    return passes


def object_samples(renderer, spec, scene_index: int, config: DatagenConfig, rng: np.random.Generator) -> list[dict]:
    """Samples of every sufficiently visible object of `spec` (loaded into `renderer`).

    Only the pixel windows under the crops are path traced (a fraction of the frame), in the
    passes `plan_windows` picks; the exposure comes from the left windows together, as a camera's
    auto-exposure would from the frame.
    """
    rig, scene = spec.rig, renderer.scene
    K, S = rig.intrinsics.K, config.crop_size
    T_cw = np.linalg.inv(rig.T_world_left)
    left = view_truth(renderer.caster, spec.objects, rig.intrinsics, rig.T_world_left)
    right = view_truth(renderer.caster, spec.objects, rig.intrinsics, rig.T_world_right, with_back=False)
    chosen = []
    for k in range(len(spec.objects)):
        left_mask, right_mask = left.instance_mask == k + 1, right.instance_mask == k + 1
        if left_mask.sum() < config.min_pixels or right_mask.sum() < config.min_pixels:
            continue
        shift = tuple(rng.uniform(-config.shift, config.shift, 3))
        boxes = stereo_boxes(left_mask, right_mask, float(rng.uniform(*config.margin)), shift=shift)
        if boxes is not None:
            chosen.append((k, boxes))
    if not chosen:
        return []
    scene.set_lighting("rgb")
    canvases = {side: np.zeros((config.height, config.width, 3), np.float32) for side in ("left", "right")}
    seed = int(spec.seed) % (2**31)
    views = (("left", rig.T_world_left), ("right", rig.T_world_right))
    windows = [(w, v) for _, boxes in chosen for v in range(2) if (w := window_of(boxes[v], config.width, config.height))]
    for n, ((x0, y0, w, h), rendered) in enumerate(plan_windows(windows)):
        for v in sorted(rendered):
            side, T_wc = views[v]
            canvases[side][y0:y0 + h, x0:x0 + w] = renderer.rgb_view(T_wc, seed + 2 * n + v, (x0, y0, w, h))
    lit = canvases["left"][canvases["left"].any(-1)]
    gain = exposure_gain(lit) if len(lit) else 1.0
    images = {side: linear_to_srgb8(c * gain) for side, c in canvases.items()}

    samples = []
    for k, boxes in chosen:
        obj = spec.objects[k]
        T_co = T_cw @ obj.T_world_object
        R, t = T_co[:3, :3], T_co[:3, 3]
        R_y = rot_y(canonical_yaw(R, t)) if SYMMETRIC[obj.asset.category] else np.eye(3)
        sample = {"R": (R @ R_y).astype(np.float32), "t": t.astype(np.float32)}
        for side, box, T_wc in (("left", boxes[0], rig.T_world_left), ("right", boxes[1], rig.T_world_right)):
            truth = truth_at_pixels(renderer.caster, spec.objects, K, T_wc, box.pixel_centres(S))
            mask = truth.index == k
            for name, nocs in (("front", truth.front), ("back", truth.back)):
                rotated = rotate_nocs(nocs.astype(np.float64), R_y, mask)
                sample[f"{side}_{name}"] = np.round(np.clip(rotated, 0, 1) * NOCS_DIVISOR).astype(np.uint16).reshape(S, S, 3)
            sample[f"{side}_rgb"] = crop_image(images[side], box, S)
            sample[f"{side}_mask"] = mask.reshape(S, S)
            sample[f"crop_{side}"] = box.as_array()
            if side == "left":  # ground-truth z-depth of the first surface, for the RGB-D baselines
                sample["left_depth"] = truth.depth.reshape(S, S).astype(np.float32)
        points = model_points_nocs(obj.asset)
        sample.update(
            category=np.int64(CATEGORIES.index(obj.asset.category)), instance=np.int64(obj.asset.index),
            scene=np.int64(scene_index), slot=np.int64(k + 1), extents=obj.asset.extents.astype(np.float32),
            nocs_scale=np.float32(obj.asset.nocs_scale), handle_visible=np.bool_(left.objects[k].handle_visible),
            K=K.astype(np.float32), baseline=np.float32(rig.baseline),
            model_points=((points - 0.5) @ R_y + 0.5).astype(np.float16))
        samples.append(sample)
    return samples


class SceneWorker:
    """Renders scenes and cuts samples; one per process (owns a PyBullet world and a renderer)."""

    def __init__(self, config: DatagenConfig, backend: str | None = None):
        from envs.renderer import StereoRenderer
        from physics.world import PhysicsWorld

        self.config = config
        self.world = PhysicsWorld()
        self.renderer = StereoRenderer(config.render_config(), sensor="none", backend=backend)
        self.intrinsics = Intrinsics(config.width, config.height, config.fx)

    def scene(self, index: int) -> list[dict]:
        """The samples of scene `index` (deterministic in (config.seed, index))."""
        rng = np.random.default_rng([self.config.seed, index])
        sampling = self.config.sampling()
        assets = sample_assets(rng, sampling)
        self.world.reset(assets, rng)
        poses = [self.world.object_pose(i) for i in range(len(assets))]
        spec = compose_scene(rng, assets, poses, self.intrinsics, sampling)
        self.renderer.scene.load(spec)
        return object_samples(self.renderer, spec, index, self.config, rng)

    def close(self) -> None:
        self.world.close()


def stack_samples(samples: list[dict]) -> dict[str, np.ndarray]:
    """Stack per-sample arrays into shard arrays (n, ...)."""
    return {key: np.stack([s[key] for s in samples]) for key in samples[0]}

