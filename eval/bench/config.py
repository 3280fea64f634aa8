"""Configuration of a benchmark run (JSON-serialisable; stored beside the records)."""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import numpy as np

from assets import CATEGORIES
from envs.env_arguments import check_env_arguments, flag, integer, mask_source, real
from envs.mitsuba_scene import DENOISE_QUALITIES, RenderConfig
from envs.sensors import check_sensor
from eval.bench.environment import ENVIRONMENT_KEYS

DEFAULT_ESTIMATORS = ("stereopose", "spd_completed", "keypose", "oracle")


@dataclass(frozen=True)
class BenchmarkConfig:
    """What a benchmark run renders, whom it asks, and what it records."""

    estimators: tuple[str, ...] = DEFAULT_ESTIMATORS
    """Estimator specs for `perception.make_estimator` (names, "module:factory", plug-ins)."""
    estimator_kwargs: dict = field(default_factory=dict)
    """Keyword arguments per estimator spec."""
    split: str = "test"
    categories: tuple[str, ...] = CATEGORIES
    scenes: int = 20
    """Scenes to run (seed = f(seed, index)); with `objects`, the most scenes to try."""
    objects: int | None = None
    """Stop once this many ground-truth objects are evaluated (scenes taken in order, the last one
    whole, so the set does not depend on the worker layout); None: run all `scenes`."""
    seed: int = 0
    num_objects: tuple[int, int] = (1, 4)
    image_size: tuple[int, int] = (640, 480)
    spp: int = RenderConfig.spp
    denoise: bool = RenderConfig.denoise
    """Denoise the RGB views with Intel Open Image Denoise (the env's `denoise`)."""
    denoise_quality: str = RenderConfig.denoise_quality
    """OIDN's mode (the env's `denoise_quality`): "high" (what the checkpoints saw), "balanced", "fast"."""
    depth_sensor: str = "active_stereo"
    min_visible_pixels: int = 100
    """Objects with fewer first-hit pixels in either view are left out of the evaluation."""
    grasp: bool = True
    """Try each estimator's best planned grasp of every object (trial mode)."""
    qualitative: int = 3
    """Scenes (the first ones) kept for qualitative sheets."""
    estimate_timeout_s: float | None = 300.0
    """An estimate call that runs longer is a recorded miss "timed out after N s" (None: no limit)."""
    estimator_threads: int = 1
    """torch threads while estimating, in every worker layout, so records do not depend on it."""
    dataset: str | None = None
    """"tod:PATH": the frames of a TOD-layout dataset (`eval.datasets`) instead of rendered scenes
    (pose only; `scenes` is then the most frames to take, in name order)."""
    masks: str = "gt"
    """The estimators' detection input (the env's `masks`): "gt", the renderer's masks and
    categories, or "learned", the trained segmenter's, matched to the objects by mask IoU
    (docs/benchmark.md §masks)."""

    def __post_init__(self) -> None:
        if not self.estimators:
            raise ValueError("no estimators given")
        repeated = sorted({s for s in self.estimators if self.estimators.count(s) > 1})
        if repeated:
            raise ValueError(f"estimators named more than once: {', '.join(repeated)}")
        check_env_arguments(self.categories, self.split, self.num_objects, self.image_size, None, 0.12, 6, 0)
        integer("spp", self.spp, 1)
        flag("denoise", self.denoise)
        if self.denoise_quality not in DENOISE_QUALITIES:
            raise ValueError(f"denoise_quality must be one of {DENOISE_QUALITIES}, got {self.denoise_quality!r}")
        check_sensor(self.depth_sensor)
        integer("scenes", self.scenes, 1)
        if self.objects is not None:
            integer("objects", self.objects, 1)
        integer("seed", self.seed, 0)
        integer("min_visible_pixels", self.min_visible_pixels, 0)
        integer("qualitative", self.qualitative, 0)
        integer("estimator_threads", self.estimator_threads, 1, 256)
        if self.estimate_timeout_s is not None:
            real("estimate_timeout_s", self.estimate_timeout_s, 0.001, 1e6)
        mask_source(self.masks)
        if self.dataset is not None and self.masks != "gt":
            raise ValueError("masks='learned' runs the env's segmenter on rendered scenes; a recorded dataset "
                             "brings its own masks (--dataset takes --masks gt)")
        if self.dataset is not None:
            from eval.datasets import parse_spec

            parse_spec(self.dataset)
            if self.grasp:
                raise ValueError("a recorded dataset is pose only: grasp must be False (--no-grasp)")

    def env_kwargs(self, ground_truth_maps: bool) -> dict:
        """The env's arguments; `masks` only when learned and `denoise_quality` only when not the
        env's default, so scene caches keyed by these arguments stay valid for default runs."""
        kwargs = {"categories": list(self.categories), "split": self.split, "num_objects": list(self.num_objects),
                  "image_size": list(self.image_size), "spp": self.spp, "depth_sensor": self.depth_sensor,
                  "ground_truth_maps": ground_truth_maps, "denoise": self.denoise}
        if self.denoise_quality != RenderConfig.denoise_quality:
            kwargs["denoise_quality"] = self.denoise_quality
        return kwargs if self.masks == "gt" else {**kwargs, "masks": self.masks}

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "BenchmarkConfig":
        """The configuration in a config.json (its environment keys, `eval.bench.environment`, aside)."""
        raw = json.loads(text)
        for key in ENVIRONMENT_KEYS:
            raw.pop(key, None)
        for key in ("estimators", "categories", "num_objects", "image_size"):
            raw[key] = tuple(raw[key])
        return cls(**raw)


def scene_id(config: BenchmarkConfig, index: int) -> str:
    """Stable scene name, e.g. "test-00007"; a dataset's frame name, e.g. "mug_3/texture_8_pose_3/000010"."""
    if config.dataset is not None:
        from eval.datasets import open_dataset

        return open_dataset(config.dataset, config.categories).name(index)
    return f"{config.split}-{index:05d}"


def scene_count(config: BenchmarkConfig) -> int:
    """How many scenes the run takes: `scenes`, or for a dataset at most its number of frames."""
    if config.dataset is None:
        return config.scenes
    from eval.datasets import open_dataset

    return min(config.scenes, len(open_dataset(config.dataset, config.categories)))


def scene_seed(config: BenchmarkConfig, index: int) -> int:
    """The env seed of scene `index`: a pure function of (config.seed, index)."""
    return int(np.random.SeedSequence([config.seed, index]).generate_state(1)[0])
