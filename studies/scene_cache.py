"""Rendered env scenes cached on disk, so diagnosis and threshold grids reuse one set of renders.

    source = SceneSource(split="train", categories=("mug",), seed=VALIDATION_SEED)
    cache = SceneCache(source)                 # under $TGRASP_CACHE_DIR/stereopose_scenes/<key>/
    obs, info = cache.scene(7)                 # rendered once, then read back

Scene `index` is the env reset with seed `scene_seed(source.seed, index)` (a 32-bit value of
SeedSequence([seed, index]), as eval.bench.config does for the benchmark). The key hashes the
source and the effective RenderConfig of the env's renderer, so renders made under other render
settings (e.g. denoising on or off) are never mixed. Each scene file holds the observation
arrays, the per-object truth of `info["objects"]` and, when the source asks for them, `info["maps"]`.
`render_choice` gives the settings a checkpoint was trained on (its render_settings.json).
"""
from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable

import numpy as np

from assets import CATEGORIES
from assets.cache import cache_dir
from common.atomic import atomic_write
from eval.records import jsonable

VALIDATION_SEED = 130013
"""Scene seed stream of the validation scenes (train-split instances). The training crops come
from perception.stereopose.datagen, whose scene i uses Generator(SeedSequence([0, i])) (two entropy words);
env scenes use SeedSequence(one 32-bit word), whose generator equals that only for the word 0 and
scene 0 (and the env also samples object counts differently), so validation scenes are not
training scenes; the stream also differs from the benchmark's and the diagnosis' (seed 0)."""
OBJECT_KEYS = ("slot", "category", "instance", "R", "t", "extents", "handle_visible", "visible_fraction", "pixels")
SCENE_KINDS = ("single", "mixed")
"""--scenes: 'single', scenes of the measured category alone; 'mixed', scenes drawn as the
benchmark draws them (eval.bench.config: all categories, 1-4 objects each), of which the objects
of the measured category are measured."""


def scene_categories(kind: str, category: str) -> tuple[str, ...]:
    """The categories the scenes of kind `kind` (SCENE_KINDS) are drawn from when `category` is measured."""
    if kind not in SCENE_KINDS:
        raise ValueError(f"scene kind must be one of {SCENE_KINDS}, got {kind!r}")
    return (category,) if kind == "single" else tuple(CATEGORIES)


def only_category(info: dict, category: str) -> dict:
    """`info` with only the objects of `category` in 'objects' (the others stay in the images and masks)."""
    return {**info, "objects": [o for o in info["objects"] if o["category"] == category]}


def scene_seed(seed: int, index: int) -> int:
    """The env seed of scene `index` of stream `seed` (32 bits of SeedSequence([seed, index]))."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


@dataclass(frozen=True)
class SceneSource:
    """Which env scenes to render: split, categories, seed stream, image size, spp, maps."""

    split: str = "train"
    categories: tuple[str, ...] = ("mug",)
    seed: int = VALIDATION_SEED
    image_size: tuple[int, int] = (640, 480)
    spp: int | None = None
    """Samples per pixel (None: the env's default)."""
    num_objects: tuple[int, int] = (1, 4)
    ground_truth_maps: bool = False
    render: tuple[tuple[str, object], ...] = ()
    """RenderConfig field overrides ((name, value), ...) on top of the env's, e.g. the settings a
    checkpoint was trained on; a ValueError names an unknown field."""

    def env_kwargs(self) -> dict:
        kwargs = {"categories": list(self.categories), "split": self.split, "num_objects": list(self.num_objects),
                  "image_size": list(self.image_size), "depth_sensor": "none",
                  "ground_truth_maps": self.ground_truth_maps}
        if self.spp is not None:
            kwargs["spp"] = int(self.spp)
        return kwargs


def render_settings(env) -> dict:
    """The env renderer's settings (RenderConfig fields and the Mitsuba backend), JSON-ready."""
    renderer = env.unwrapped.renderer
    config = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(renderer.config).items()}
    return {"render_config": config, "backend": renderer.backend}


def parse_render_overrides(items: list[str]) -> tuple[tuple[str, object], ...]:
    """['field=json', ...] -> sorted ((field, value), ...) for SceneSource.render (checked when used)."""
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ValueError(f"render override {item!r} must be FIELD=VALUE, e.g. denoise=false")
        try:
            out[name] = json.loads(text)
        except json.JSONDecodeError:
            out[name] = text
    return tuple(sorted(out.items()))


TRAINED_KEYS = ("ir_spp", "denoise", "denoise_guides", "sampler", "max_depth", "sample_dark_lights")
"""Keys of a checkpoint's render record (envs.render_settings) that become RenderConfig overrides."""


def render_choice(checkpoint: str | Path, spp: int | None, items: list[str], as_trained: bool) -> tuple[int | None,
                                                                                                     tuple]:
    """(spp, RenderConfig overrides) of a run: the checkpoint's recorded render settings when
    `as_trained` and it has a record (explicit `spp` / `items` win), else the explicit ones alone."""
    from envs.render_settings import read_render_settings

    explicit = dict(parse_render_overrides(items))
    record = read_render_settings(checkpoint) if as_trained else None
    if not record:
        return spp, tuple(sorted(explicit.items()))
    trained = {k: record[k] for k in TRAINED_KEYS if k in record}
    return (spp if spp is not None else record.get("spp")), tuple(sorted({**trained, **explicit}.items()))


def override_render_config(env, overrides: dict) -> None:
    """Give `env` a renderer whose RenderConfig is the env's with `overrides` (same sensor and backend)."""
    from envs.renderer import StereoRenderer

    renderer = env.unwrapped.renderer
    known = {f.name for f in fields(renderer.config)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown RenderConfig field(s) {unknown}; known: {sorted(known)}")
    env.unwrapped.renderer = StereoRenderer(replace(renderer.config, **overrides), sensor=renderer.sensor,
                                            backend=renderer.backend)


class SceneCache:
    """Renders scenes of `source` on first use and stores them under the cache directory."""

    def __init__(self, source: SceneSource, root: Path | None = None):
        from envs.transparent_grasp_env import TransparentGraspEnv

        self.source = source
        self.env = TransparentGraspEnv(**source.env_kwargs())
        if source.render:
            override_render_config(self.env, dict(source.render))
        # keyed by the effective RenderConfig, not by how it was asked for (overrides or defaults)
        self.settings = {"source": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(source).items()
                                    if k != "render"}, **render_settings(self.env)}
        key = hashlib.sha256(json.dumps(self.settings, sort_keys=True).encode()).hexdigest()[:16]
        self.dir = (Path(root) if root is not None else cache_dir("stereopose_scenes")) / key
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "settings.json").write_text(json.dumps(self.settings, indent=1))
        self.rendered = 0
        """Scenes this instance had to render (the others were read from disk)."""

    def path(self, index: int) -> Path:
        return self.dir / f"scene-{index:05d}.npz"

    def scene(self, index: int) -> tuple[dict, dict]:
        """(observation dict, info with 'objects' [and 'maps']) of scene `index`."""
        path = self.path(index)
        if path.exists():
            return load_scene(path)
        obs, info = self.env.reset(seed=scene_seed(self.source.seed, index))
        save_scene(path, obs, info)
        self.rendered += 1
        return load_scene(path)

    def close(self) -> None:
        self.env.close()


def scan_scenes(source: SceneSource, objects: int, max_scenes: int,
                per_scene: Callable[[int, dict, dict], int]) -> dict:
    """Calls per_scene(index, observation dict, info) -> objects it measured on the cached scenes
    0, 1, ... of `source` until `objects` objects or `max_scenes` scenes; returns the render
    settings with the cache's facts (cache_dir, scenes, rendered)."""
    cache = SceneCache(source)
    count, index = 0, 0
    try:
        while count < objects and index < max_scenes:
            obs, info = cache.scene(index)
            count += per_scene(index, obs, info)
            index += 1
        return {**cache.settings, "cache_dir": str(cache.dir), "scenes": index, "rendered": cache.rendered}
    finally:
        cache.close()


def scene_records(source: SceneSource, objects: int, max_scenes: int,
                  records_of: Callable[[dict, dict], list[dict]]) -> tuple[list[dict], dict]:
    """(the first `objects` records that records_of(observation dict, info) gives over the cached
    scenes of `source`, each with its 'scene' index; the render settings of `scan_scenes`)."""
    records: list[dict] = []

    def per_scene(index: int, obs: dict, info: dict) -> int:
        found = [{"scene": index, **r} for r in records_of(obs, info)]
        records.extend(found)
        return len(found)

    settings = scan_scenes(source, objects, max_scenes, per_scene)
    return records[:objects], settings


def save_scene(path: Path, obs: dict, info: dict) -> None:
    """Write obs arrays, object truth (JSON) and maps (if any) atomically to `path` (.npz)."""
    arrays = {f"obs/{k}": np.asarray(v) for k, v in obs.items()}
    arrays.update({f"maps/{k}": np.asarray(v) for k, v in info.get("maps", {}).items()})
    objects = jsonable([{k: o[k] for k in OBJECT_KEYS} for o in info["objects"]])
    arrays["objects_json"] = np.frombuffer(json.dumps(objects).encode(), np.uint8)

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:  # a file object: numpy adds no ".npz" to the temporary name
            np.savez_compressed(f, **arrays)

    atomic_write(path, write)


def load_scene(path: Path) -> tuple[dict, dict]:
    """Inverse of `save_scene`: (obs, info) with R, t, extents as arrays."""
    with np.load(path) as data:
        obs = {k[4:]: data[k] for k in data.files if k.startswith("obs/")}
        maps = {k[5:]: data[k] for k in data.files if k.startswith("maps/")}
        objects = json.loads(data["objects_json"].tobytes().decode())
    for o in objects:
        for k in ("R", "t", "extents"):
            o[k] = np.asarray(o[k], np.float64)
    info = {"objects": objects}
    if maps:
        info["maps"] = maps
    return obs, info


def add_scene_arguments(parser: argparse.ArgumentParser, categories: list[str]) -> None:
    """The diagnosis commands' options: --split, --categories (default `categories`), --objects,
    --seed, --scenes, the render options (`add_render_arguments`), --min-pixels, --max-scenes, --threads and --device."""
    parser.add_argument("--split", default="test", choices=("train", "test"))
    parser.add_argument("--categories", nargs="+", default=categories, choices=list(CATEGORIES))
    parser.add_argument("--objects", type=int, nargs="+", default=[60],
                        help="objects per category: one count for all, or one per --categories entry")
    parser.add_argument("--seed", type=int, default=0, help="scene seed stream")
    add_kind_argument(parser)
    add_render_arguments(parser)
    parser.add_argument("--min-pixels", type=int, default=100)
    parser.add_argument("--max-scenes", type=int, default=2000, help="give up on a category after this many scenes")
    parser.add_argument("--threads", type=int, default=1, help="torch / drjit threads")
    parser.add_argument("--device", default="cpu")


def add_validation_arguments(parser: argparse.ArgumentParser) -> None:
    """The validation commands' options: --split (must be train), --categories, --objects, --seed
    (default VALIDATION_SEED), --scenes, the render options, --min-pixels, --max-scenes, --threads, --device."""
    parser.add_argument("--split", default="train", help="must be 'train': choices are never made on test")
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=list(CATEGORIES))
    parser.add_argument("--objects", type=int, default=100, help="validation objects per category")
    parser.add_argument("--seed", type=int, default=VALIDATION_SEED, help="validation scene seed stream")
    add_kind_argument(parser)
    add_render_arguments(parser)
    parser.add_argument("--min-pixels", type=int, default=100)
    parser.add_argument("--max-scenes", type=int, default=2000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu")


def check_validation_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """A parser error unless --split is train and --objects >= 1."""
    if args.split != "train":
        parser.error(f"--split must be 'train' (validation scenes of train-split instances), got {args.split!r}")
    if args.objects < 1:
        parser.error("--objects must be >= 1")


def add_kind_argument(parser: argparse.ArgumentParser) -> None:
    """--scenes single|mixed (SCENE_KINDS)."""
    parser.add_argument("--scenes", default="single", choices=SCENE_KINDS,
                        help="'single': scenes of the measured category alone (default); 'mixed': scenes drawn "
                             "as the benchmark draws them (all categories, 1-4 objects), its objects of the category")


def add_render_arguments(parser) -> None:
    """The render options both commands take: --image-size, --spp, --render FIELD=VALUE and
    --render-as trained|env (see `render_choice`)."""
    parser.add_argument("--image-size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=None)
    parser.add_argument("--render", action="append", default=[], metavar="FIELD=VALUE",
                        help="RenderConfig override (JSON value), e.g. denoise=false")
    parser.add_argument("--render-as", default="trained", choices=("trained", "env"),
                        help="'trained': render as the checkpoint's render_settings.json records (default); "
                             "'env': the env's current defaults")
