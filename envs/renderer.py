"""The stereo renderer: refractive RGB pair, depth sensor, and exact ground-truth maps of a scene.

    renderer = StereoRenderer(RenderConfig(width=640, height=480), sensor="active_stereo")
    out = renderer.render(spec)          # spec: envs.scene.SceneSpec
    out.left_rgb, out.right_rgb, out.depth, out.left.front_nocs, out.right.instance_mask, ...
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from envs.denoise import Denoiser
from envs.gt_maps import RayCaster, ViewTruth, view_truth
from envs.mitsuba_scene import MitsubaScene, RenderConfig
from envs.scene import SceneSpec
from envs.sensors import check_sensor
from envs.sensors.active_stereo import (ActiveStereoConfig, disparity_to_depth, ir_exposure, ir_to_uint8,
                                        sgbm_disparity)
from envs.sensors.heuristic import HeuristicConfig, heuristic_depth
from envs.textures import linear_to_srgb8


@dataclass
class RenderOutput:
    """Everything rendered for one scene. Images are (H, W[, 3]); depths in metres, 0 = none."""

    left_rgb: np.ndarray
    right_rgb: np.ndarray
    left: ViewTruth
    right: ViewTruth
    depth: np.ndarray
    """Sensor depth registered to the left camera (zeros for sensor "none")."""
    ir_left: np.ndarray | None = None
    """uint8 IR images at the config's `ir_size` (the image size divided by `ir_scale`)."""
    ir_right: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)
    """Wall seconds per stage."""


def make_denoiser(backend: str, threads: int, quality: str = "high") -> Denoiser:
    """OIDN on CUDA when Mitsuba renders on cuda, else on the CPU with Dr.Jit's thread count."""
    return Denoiser("cuda", quality=quality) if backend == "cuda" else Denoiser("cpu", threads=threads, quality=quality)


def exposure_gain(linear: np.ndarray, key: float = 0.18) -> float:
    """Auto-exposure: the gain that maps the image's log-average luminance to `key`."""
    lum = linear @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    return float(np.clip(key / np.exp(np.log(lum + 1e-4).mean()), 0.05, 20.0))


class StereoRenderer:
    """Renders `SceneSpec`s with one persistent Mitsuba scene (kernels compile once)."""

    def __init__(self, config: RenderConfig = RenderConfig(), sensor: str = "active_stereo",
                 backend: str | None = None, stereo: ActiveStereoConfig = ActiveStereoConfig(),
                 heuristic: HeuristicConfig = HeuristicConfig()):
        self.config = config
        self.sensor = check_sensor(sensor)
        self.stereo = stereo
        self.heuristic = heuristic
        self.scene = MitsubaScene(config, backend)
        self.caster = RayCaster(self.scene)
        self.denoiser = (make_denoiser(self.backend, self.scene.dr.thread_count(), config.denoise_quality)
                         if config.denoise else None)

    @property
    def backend(self) -> str:
        return self.scene.backend.name

    def render(self, spec: SceneSpec, nocs_maps: bool = True) -> RenderOutput:
        """Render `spec`. Without `nocs_maps` the right view's back NOCS map is skipped (zeros)
        and its handle flags count front hits only; everything the env observes is still exact."""
        c = self.config
        intr = spec.rig.intrinsics
        if (intr.width, intr.height) != (c.width, c.height):
            raise ValueError(f"rig is {intr.width}x{intr.height} but the renderer was built for {c.width}x{c.height}")
        timings: dict[str, float] = {}
        clock = time.perf_counter()

        def lap(name: str) -> None:
            nonlocal clock
            now = time.perf_counter()
            timings[name] = now - clock
            clock = now

        seed = int(spec.seed) % (2**31)
        self.scene.load(spec)
        self.scene.set_lighting("rgb")
        lap("load")
        left_raw = self.scene.render(spec.rig.T_world_left, c.spp, seed, aovs=self.guided)
        lap("rgb_left")
        right_raw = self.scene.render(spec.rig.T_world_right, c.spp, seed + 1, aovs=self.guided)
        lap("rgb_right")
        left_lin, right_lin = self.finish_rgb(left_raw), self.finish_rgb(right_raw)
        if c.denoise:
            lap("denoise")
        gain = exposure_gain(left_lin)
        left_rgb, right_rgb = linear_to_srgb8(left_lin * gain), linear_to_srgb8(right_lin * gain)

        left = view_truth(self.caster, spec.objects, intr, spec.rig.T_world_left)
        right = view_truth(self.caster, spec.objects, intr, spec.rig.T_world_right, with_back=nocs_maps)
        lap("gt_maps")

        out = RenderOutput(left_rgb, right_rgb, left, right, np.zeros((c.height, c.width), np.float32))
        out.depth, out.ir_left, out.ir_right = self._sensor(spec, left, seed, timings)
        out.timings = timings
        return out

    def _sensor(self, spec: SceneSpec, left: ViewTruth, seed: int, timings: dict[str, float]):
        """(depth, ir_left, ir_right) of the configured sensor for the loaded scene."""
        c, intr = self.config, spec.rig.intrinsics
        rng = np.random.default_rng(seed)
        start = time.perf_counter()
        if self.sensor == "active_stereo":
            self.scene.set_lighting("ir")
            ir_l = self.scene.render_ir(spec.rig.pose("ir_left"), c.ir_spp, seed + 2)
            ir_r = self.scene.render_ir(spec.rig.pose("ir_right"), c.ir_spp, seed + 3)
            gain = ir_exposure(ir_l, self.stereo)
            ir_left, ir_right = ir_to_uint8(ir_l, gain, rng, self.stereo), ir_to_uint8(ir_r, gain, rng, self.stereo)
            middle = time.perf_counter()
            timings["ir_render"] = middle - start
            disparity = sgbm_disparity(ir_left, ir_right, self.stereo)
            depth = disparity_to_depth(disparity, intr.fx / c.ir_scale, spec.rig.ir_baseline, self.stereo)
            if c.ir_scale > 1:
                depth = np.repeat(np.repeat(depth, c.ir_scale, axis=0), c.ir_scale, axis=1)
            timings["ir_matching"] = time.perf_counter() - middle
            return depth, ir_left, ir_right
        if self.sensor == "heuristic":
            depth = heuristic_depth(left.depth, left.background_depth, left.instance_mask, rng, self.heuristic)
            timings["heuristic_depth"] = time.perf_counter() - start
            return depth, None, None
        return np.zeros((c.height, c.width), np.float32), None, None

    @property
    def guided(self) -> bool:
        """Whether the RGB views are rendered with denoiser guides (`MitsubaScene.render(aovs=...)`)."""
        return self.config.denoise and self.config.denoise_guides != "none"

    def finish_rgb(self, raw: np.ndarray) -> np.ndarray:
        """(H, W, 3) linear RGB from `MitsubaScene.render(..., aovs=self.guided)`'s (H, W, 3 or 9)
        output: denoised (with its albedo and normal guides when it has them) when the config
        denoises, else as is."""
        if self.denoiser is None:
            return raw[..., :3]
        if raw.shape[2] == 9:
            return self.denoiser(raw[..., :3], raw[..., 3:6], raw[..., 6:9])
        return self.denoiser(raw)

    def rgb_view(self, T_world_camera: np.ndarray, seed: int,
                 window: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """(H, W, 3) linear RGB of the loaded scene as the env sees it (config spp, denoised when
        the config says so); `window` as in `MitsubaScene.render`. Call `scene.set_lighting("rgb")`
        first."""
        c = self.config
        return self.finish_rgb(self.scene.render(T_world_camera, c.spp, seed, window, aovs=self.guided))

    def render_sensor_only(self, spec: SceneSpec) -> tuple[np.ndarray, ViewTruth]:
        """Sensor depth and the left view's ground truth, without the RGB pair (sensor studies)."""
        self.scene.load(spec)
        left = view_truth(self.caster, spec.objects, spec.rig.intrinsics, spec.rig.T_world_left)
        depth, _, _ = self._sensor(spec, left, int(spec.seed) % (2**31), {})
        return depth, left
