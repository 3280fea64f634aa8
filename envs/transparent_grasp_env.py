"""The transparent-object grasping environment (gymnasium)."""
from __future__ import annotations

import copy
import time

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ClosedEnvironmentError

from assets import CATEGORIES
from envs.camera import Intrinsics
from envs.detection import learned_detection, perturb_masks, remap_slots
from envs.env_arguments import RENDER_BACKENDS, check_env_arguments, flag, integer, mask_source
from envs.mitsuba_scene import RenderConfig
from physics.world import PhysicsWorld
from envs.renderer import RenderOutput, StereoRenderer
from envs.scene import SceneSpec
from envs.scene_sampler import SceneSampling, compose_scene, sample_assets
from envs.sensors import check_sensor
from grasping.config import MAX_OPENING, Workspace
from grasping.execution import GraspExecutor, GraspResult

MOVED = 1e-3
"""An object whose position changed more than this (m) during a failed grasp forces a re-render."""


def check_reset_options(options) -> None:
    """ValueError unless `options` is None or an empty dict (the env takes no reset options)."""
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict or None, got {type(options).__name__} {options!r:.40}")
    if options:
        raise ValueError(f"unknown reset option(s) {', '.join(map(repr, sorted(map(str, options))))}: "
                         "TransparentGraspEnv.reset takes no options")


class TransparentGraspEnv(gym.Env):
    """Pick glass bottles, cups and mugs off a table, seen through stereo RGB and a depth sensor.

    ## Description
    Each episode drops `num_objects` procedural glass objects (categories `categories`, instances
    of `split`) on a table in PyBullet and lets them settle. A stereo rig looks at them: left and
    right RGB images are path traced with Mitsuba 3 (closed dielectric glass that refracts the
    textured table and backdrop), and a RealSense-like active-stereo depth sensor (IR dot
    projector, two IR cameras 55 mm apart, SGBM) reports depth that fails on glass as real ones do.
    The agent grasps one object per step with a floating parallel-jaw gripper.

    ## Action Space
    `Box(8,)` float32: TCP position (3, world frame, m, inside the workspace box), TCP orientation
    quaternion (4, x y z w; normalised here), opening width (m, 0..0.08). TCP frame: z = approach
    direction, x = the line between the fingertips. Bad actions (NaN, infinite, zero quaternion,
    width out of range, TCP outside the workspace, wrong shape) raise ValueError.

    ## Observation Space
    `Dict` with fixed shapes (H, W = image_size[1], image_size[0]; K_max = max_objects):
    `left_rgb`, `right_rgb` (H, W, 3) uint8; `depth` (H, W) float32 raw sensor depth registered to
    the left camera (m, 0 = no reading); `instance_mask`, `instance_mask_right` (H, W) uint8 (0 =
    none, i = slot i: the detection input, optionally noisy); `category` (K_max,) int64 (category
    id of slot i at index i - 1, −1 = empty); `K` (3, 3) intrinsics of both views; `baseline` (1,)
    stereo baseline (m; shape (1,), not (), which RL clients such as stable-baselines3 need);
    `T_world_camera` (4, 4) left camera pose (OpenCV axes). With `masks="learned"` the masks,
    slots and categories are the trained segmenter's (`envs.segmenter`, run on the two RGB views:
    its instances, its categories, its left-right association), and `slot_score` (K_max,)
    float64 adds each slot's confidence in [0, 1] (0 = empty slot). Ground truth is never in the
    observation.

    ## Rewards
    1.0 when the attempt ends with an object held above the table, touching both fingers, after
    a lift of 15 cm and a shake; else 0.0.

    ## Reset options
    `reset(seed=None, options=None)`: the env takes no reset options. `options` may be None or an
    empty dict; any key is a ValueError naming it, and so is a value that is not a dict.

    ## Starting State
    Random objects, settled; random glass (IOR 1.45–1.55, slight tint), textures, lights and camera
    (0.45–0.75 m away, 30–65° elevation, looking at the objects). All drawn from the generator
    seeded by `reset(seed=...)`: the same seed gives bit-identical observations.

    ## Episode End
    A held object is removed and the scene settles and is re-rendered. `terminated` when the table
    is clear; `truncated` by the registered time limit (`max_episode_steps`).

    ## Arguments
    `categories`, `split` ("train"/"test", disjoint instances), `num_objects` (int or [lo, hi]),
    `image_size` ([W, H]), `fx` (focal length px, default 600 at 640 px wide), `spp`,
    `depth_sensor` ("active_stereo", "heuristic", "none"), `ground_truth_maps` (bool: put depth and
    NOCS maps in `info`), `render_backend` ("auto", "cuda", "llvm", "scalar"), `baseline` (m),
    `max_objects` (K_max), `mask_noise_px`, `render_mode` ("rgb_array": the left image), `denoise`
    (bool, default True: the RGB views are denoised with Intel Open Image Denoise; IR stays raw),
    `denoise_quality` (OIDN's mode: "high", the default and what the shipped checkpoints saw,
    "balanced" or "fast", about half the denoiser's time; `envs.mitsuba_scene.RenderConfig`),
    `masks` ("gt", the default: the renderer's masks and true categories; "learned": the trained
    segmenter's, which takes `mask_noise_px` = 0).
    Every argument is checked when the env is built; a bad one is a ValueError naming it and its
    allowed range (`envs/env_arguments.py`: image sides 16–8192 px, baseline 0.005–0.5 m,
    1 <= num_objects <= max_objects <= 255, integer spp >= 1, fx > 0, 0 <= mask_noise_px <= 64).
    Every returned observation and info is a fresh copy: changing it in place changes nothing else.

    ## Info
    `objects`: one dict per object on the table with `slot`, `category`, `instance`, `R`, `t`
    (object -> left camera), `extents`, `handle_visible`, `visible_fraction`, `pixels`;
    `gt_masks`: the renderer's exact `instance_mask` and `instance_mask_right` (H, W) uint8 in the
    slots of `objects` (with `masks="gt"` and no mask noise, the observation's masks);
    `grasp` (after a step): success, held object slot, failure reason, ...; `settle`: the physics
    report; `physics_blowup`: blow-up reports ([] normally); with
    `ground_truth_maps=True` also `maps`: `depth_gt` and front/back NOCS of both views (H, W, 3).
    Wall-clock timings of the last call are in `env.unwrapped.timings` (infos stay deterministic).

    ## Trial mode
    `env.unwrapped.trial(action)` attempts a grasp from the current physics state and restores it
    afterwards, without re-rendering, so several estimators can be judged on one observation.

    ## Closing
    `close()` frees the physics client (calling it again does nothing); `reset()`, `step()` and
    `trial()` on a closed env raise `gymnasium.error.ClosedEnvironmentError`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, categories=CATEGORIES, split: str = "test", num_objects=(1, 4),
                 image_size=(640, 480), fx: float | None = None, spp: int = RenderConfig.spp,
                 depth_sensor: str = "active_stereo", ground_truth_maps: bool = False,
                 render_backend: str = "auto", baseline: float = 0.12, max_objects: int = 6,
                 mask_noise_px: int = 0, render_mode: str | None = None, denoise: bool = True,
                 masks: str = "gt", denoise_quality: str = "high"):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unsupported render_mode {render_mode!r}; only 'rgb_array'")
        if render_backend not in RENDER_BACKENDS:
            raise ValueError(f"render_backend must be one of {RENDER_BACKENDS}, got {render_backend!r}")
        args = check_env_arguments(categories, split, num_objects, image_size, fx, baseline, max_objects,
                                   mask_noise_px)
        spp = integer("spp", spp, 1)
        self.masks = mask_source(masks, args.mask_noise_px)
        width, height, max_objects = args.width, args.height, args.max_objects
        self.render_mode = render_mode
        self.sampling = SceneSampling(categories=args.categories, split=args.split, num_objects=args.num_objects,
                                      baseline=args.baseline)
        self.intrinsics = Intrinsics(width, height, args.fx)
        self.ground_truth_maps = flag("ground_truth_maps", ground_truth_maps)
        self.mask_noise_px = args.mask_noise_px
        self.max_objects = max_objects
        self.renderer = StereoRenderer(RenderConfig(width=width, height=height, spp=int(spp), max_objects=max_objects,
                                                    denoise=denoise, denoise_quality=denoise_quality),
                                       sensor=check_sensor(depth_sensor),
                                       backend=None if render_backend == "auto" else render_backend)
        self.world = PhysicsWorld()
        self.workspace = Workspace()
        self.executor = GraspExecutor(self.world, workspace=self.workspace)
        self.segmenter = None
        if self.masks == "learned":
            from envs.segmenter.segmenter import Segmenter  # torch is imported only for learned masks

            self.segmenter = Segmenter.load()
        observation = {
            "left_rgb": spaces.Box(0, 255, (height, width, 3), np.uint8),
            "right_rgb": spaces.Box(0, 255, (height, width, 3), np.uint8),
            "depth": spaces.Box(0.0, np.inf, (height, width), np.float32),
            "instance_mask": spaces.Box(0, max_objects, (height, width), np.uint8),
            "instance_mask_right": spaces.Box(0, max_objects, (height, width), np.uint8),
            "category": spaces.Box(-1, len(CATEGORIES) - 1, (max_objects,), np.int64),
            "K": spaces.Box(-np.inf, np.inf, (3, 3), np.float64),
            "baseline": spaces.Box(0.0, np.inf, (1,), np.float64),
            "T_world_camera": spaces.Box(-np.inf, np.inf, (4, 4), np.float64),
        }
        if self.segmenter is not None:
            observation["slot_score"] = spaces.Box(0.0, 1.0, (max_objects,), np.float64)
        self.observation_space = spaces.Dict(observation)
        self.action_space = spaces.Box(
            np.array([*self.workspace.low, -1, -1, -1, -1, 0.0], np.float32),
            np.array([*self.workspace.high, 1, 1, 1, 1, MAX_OPENING], np.float32), dtype=np.float32)
        self._spec: SceneSpec | None = None
        self._obs: dict | None = None
        self._info: dict = {}
        self._renders = 0
        self._closed = False
        self.timings: dict[str, float] = {}
        """Wall seconds of the last reset/step's stages (rendering, physics, grasp)."""

    # -- episode --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._check_open("reset")
        check_reset_options(options)
        super().reset(seed=seed)
        start = time.perf_counter()
        rng = self.np_random
        assets = sample_assets(rng, self.sampling)
        report = self.world.reset(assets, rng)
        physics = time.perf_counter() - start
        poses = [self.world.object_pose(i) for i in range(len(assets))]
        self._spec = compose_scene(rng, assets, poses, self.intrinsics, self.sampling)
        self._renders = 0
        self._settle = {"settled": report.settled, "attempts": report.attempts, "problems": list(report.problems)}
        obs, info = self._observe()
        self.timings["physics_reset"] = physics
        return obs, info

    def step(self, action):
        self._check_open("step")
        if self._spec is None:
            raise RuntimeError("call reset() before step()")
        before = {i: self.world.object_pose(i)[:3, 3].copy() for i in self.world.active_indices()}
        result = self.executor.execute(action)
        reward = 1.0 if result.success else 0.0
        if result.success:
            self.world.remove_object(result.object_index)
        self.world.settle()
        moved = result.success or any(np.linalg.norm(self.world.object_pose(i)[:3, 3] - p) > MOVED
                                      for i, p in before.items() if i in self.world.active_indices())
        if moved:
            obs, info = self._observe()
        else:
            obs, info = self._fresh_copies()
            self.timings = {}
        info["grasp"] = self._grasp_info(result)
        info["physics_blowup"] = [str(b) for b in self.world.check_blowup()] + list(result.blowups)
        terminated = not self.world.active_indices()
        return obs, reward, terminated, False, info

    def trial(self, action) -> dict:
        """Attempt a grasp from the current state, restore the state; no re-render. The grasp info."""
        self._check_open("trial")
        if self._spec is None:
            raise RuntimeError("call reset() before trial()")
        return self._grasp_info(self.executor.trial(action))

    def render(self):
        if self.render_mode == "rgb_array" and self._obs is not None:
            return self._obs["left_rgb"].copy()
        return None

    def close(self):
        self.world.close()
        self._closed = True

    # -- internals ------------------------------------------------------------------------
    def _check_open(self, call: str) -> None:
        if self._closed:
            raise ClosedEnvironmentError(f"{call}() called on a closed {type(self).__name__}; make a new env")

    def _grasp_info(self, result: GraspResult) -> dict:
        """The attempt as a dict (wall time goes to `self.timings`, keeping infos deterministic)."""
        info = result.as_dict()
        self.timings["grasp"] = info.pop("wall_time")
        info["slot"] = None if result.object_index is None else result.object_index + 1
        return info

    def _observe(self) -> tuple[dict, dict]:
        """Render the current world state with the episode's rig and environment."""
        active = self.world.active_indices()
        objects = tuple(obj.__class__(self.world.asset(i), self.world.object_pose(i), obj.material)
                        for i, obj in ((i, self._spec.objects[i]) for i in active))
        spec = SceneSpec(objects, self._spec.rig, self._spec.environment, seed=self._spec.seed + 7919 * self._renders)
        self._renders += 1
        out = self.renderer.render(spec, nocs_maps=self.ground_truth_maps)
        slots = np.array([i + 1 for i in active], np.uint8)
        rng = self.np_random
        gt_left, gt_right = remap_slots(out.left.instance_mask, slots), remap_slots(out.right.instance_mask, slots)
        left_mask = perturb_masks(gt_left, self.mask_noise_px, rng)
        right_mask = perturb_masks(gt_right, self.mask_noise_px, rng)
        category = np.full(self.max_objects, -1, np.int64)
        for i in active:
            category[i] = CATEGORIES.index(self.world.asset(i).category)
        rig = spec.rig
        obs = {"left_rgb": out.left_rgb, "right_rgb": out.right_rgb, "depth": out.depth.astype(np.float32),
               "instance_mask": left_mask, "instance_mask_right": right_mask, "category": category,
               "K": rig.intrinsics.K, "baseline": np.array([rig.baseline], np.float64), "T_world_camera": rig.T_world_left.copy()}
        info = {"objects": self._object_truth(spec, active, out), "settle": dict(self._settle),
                "physics_blowup": [str(b) for b in self.world.check_blowup()],
                "gt_masks": {"instance_mask": gt_left, "instance_mask_right": gt_right}}
        self.timings = dict(out.timings)
        if self.segmenter is not None:
            start = time.perf_counter()
            obs.update(learned_detection(self.segmenter, out.left_rgb, out.right_rgb, rig.intrinsics.K, rig.baseline,
                                         self.max_objects))
            self.timings["segment"] = time.perf_counter() - start
        if self.ground_truth_maps:
            info["maps"] = {"depth_gt": out.left.depth, "left_front": out.left.front_nocs, "left_back": out.left.back_nocs,
                            "right_front": out.right.front_nocs, "right_back": out.right.back_nocs,
                            "left_instance": gt_left, "right_instance": gt_right}
        self._obs, self._info = obs, info
        return self._fresh_copies()

    def _fresh_copies(self) -> tuple[dict, dict]:
        """Copies of the cached observation and info: a caller's in-place change never reaches them."""
        return {k: v.copy() for k, v in self._obs.items()}, copy.deepcopy(self._info)

    def _object_truth(self, spec: SceneSpec, active: list[int], out: RenderOutput) -> list[dict]:
        T_cw = np.linalg.inv(spec.rig.T_world_left)
        truth = []
        for k, i in enumerate(active):
            T_co = T_cw @ spec.objects[k].T_world_object
            asset = spec.objects[k].asset
            view = out.left.objects[k]
            truth.append({"slot": i + 1, "category": asset.category, "instance": asset.name,
                          "R": T_co[:3, :3].copy(), "t": T_co[:3, 3].copy(), "extents": asset.extents.copy(),
                          "handle_visible": view.handle_visible, "visible_fraction": view.visible_fraction,
                          "pixels": view.pixels})
        return truth
