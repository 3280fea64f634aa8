"""Render segmentation training data from the env into `segmentation-shards-v1` shards.

    python -m perception.segmentation.datagen --split train --scenes 300            # training stream (seed 0)
    python -m perception.segmentation.datagen --split train --scenes 32 --seed 1    # validation stream

Scene i is `TransparentGraspEnv(split, categories, num_objects, image_size, ...).reset(seed=s_i)`
with s_i a pure function of (--seed, i): the benchmark's scene sampler and renderer, stereo RGB
plus the ground-truth instance masks and categories of both views. Default --out: a directory
under $TGRASP_CACHE_DIR/segmentation_shards/ named by the settings. Written by
`perception.training.shard_writer`: an interrupted run resumes where it stopped (finished shards
are skipped) and gives the same data.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

import numpy as np

from assets import CATEGORIES
from assets.cache import cache_dir
from envs.mitsuba_scene import RenderConfig
from perception.segmentation.shards import FORMAT, write_segmentation_shard
from perception.training.shard_writer import ShardJob, write_shards


@dataclass(frozen=True)
class SegmentationDataConfig:
    """What the generator renders (the env's arguments) and how it is split into shards."""

    split: str = "train"
    """Instance split ("train" / "test")."""
    categories: tuple[str, ...] = CATEGORIES
    """Categories the scenes draw from."""
    seed: int = 0
    """Scene i is the env reset with seed `scene_seed(seed, i)`."""
    width: int = 320
    """Render width (px); the env's fx scales with it (600 px at 640 wide)."""
    height: int = 240
    """Render height (px)."""
    num_objects: tuple[int, int] = (1, 4)
    """Inclusive range of objects per scene (the benchmark's)."""
    spp: int = RenderConfig.spp
    """RGB samples per pixel (the env's default)."""
    denoise: bool = RenderConfig.denoise
    """Denoise the RGB views as the env does."""
    max_objects: int = 6
    """Slots of the per-scene category array (the env's default K_max)."""
    scenes_per_shard: int = 8
    """Scenes per shard file."""

    def record(self) -> dict:
        """Every field as JSON-ready values (the manifest's "generator")."""
        out = asdict(self)
        out["categories"], out["num_objects"] = list(self.categories), list(self.num_objects)
        return out

    def default_out(self) -> Path:
        """$TGRASP_CACHE_DIR/segmentation_shards/<split>-s<seed>-<W>x<H>-spp<spp>[-raw]."""
        cats = "" if tuple(self.categories) == CATEGORIES else "-" + "_".join(self.categories)
        name = f"{self.split}{cats}-s{self.seed}-{self.width}x{self.height}-spp{self.spp}{'' if self.denoise else '-raw'}"
        return cache_dir("segmentation_shards") / name


def scene_seed(seed: int, index: int) -> int:
    """The env seed of scene `index` of stream `seed`."""
    return int(np.random.SeedSequence([seed, index, 26]).generate_state(1)[0])


class SceneWorker:
    """One env per process; `scene(i)` is scene i's record."""

    def __init__(self, config: SegmentationDataConfig, backend: str | None = None):
        from envs.transparent_grasp_env import TransparentGraspEnv

        self.config = config
        self.env = TransparentGraspEnv(categories=tuple(config.categories), split=config.split,
                                       num_objects=tuple(config.num_objects), image_size=(config.width, config.height),
                                       spp=config.spp, depth_sensor="none", max_objects=config.max_objects,
                                       denoise=config.denoise, render_backend=backend or "auto")

    def scene(self, index: int) -> list[dict[str, np.ndarray]]:
        """[the record of scene `index`] (deterministic in (config.seed, index))."""
        obs, _ = self.env.reset(seed=scene_seed(self.config.seed, index))
        return [{"left_rgb": obs["left_rgb"], "right_rgb": obs["right_rgb"], "left_mask": obs["instance_mask"],
                 "right_mask": obs["instance_mask_right"], "category": obs["category"], "K": obs["K"],
                 "baseline": np.float32(obs["baseline"][0]), "scene": np.int64(index)}]

    def close(self) -> None:
        self.env.close()


def generate(config: SegmentationDataConfig, scenes: int, out: Path, workers: int = 1, backend: str | None = None,
             progress: bool = True) -> dict:
    """Render `scenes` scenes into shards under `out`, skipping finished shards; returns the manifest."""
    if scenes < 1:
        raise ValueError(f"--scenes must be >= 1, got {scenes}")
    header = {"format": FORMAT, "width": config.width, "height": config.height, "max_objects": config.max_objects,
              "split": config.split, "categories": list(config.categories), "seed": config.seed,
              "generator": config.record()}
    write = partial(write_segmentation_shard, height=config.height, width=config.width, max_objects=config.max_objects)
    job = ShardJob(Path(out), scenes, config.scenes_per_shard, partial(SceneWorker, config, backend),
                   SceneWorker.scene, write, header, f"segmentation {config.split}", "scene")
    return write_shards(job, workers, progress)


def main(argv: list[str] | None = None) -> dict:
    defaults = SegmentationDataConfig()
    p = argparse.ArgumentParser(prog="python -m perception.segmentation.datagen", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--split", default="train", choices=("train", "test"))
    p.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    p.add_argument("--scenes", type=int, required=True)
    p.add_argument("--out", type=Path, default=None, help="shard directory (default: under $TGRASP_CACHE_DIR)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=int, nargs=2, default=(defaults.width, defaults.height), metavar=("W", "H"))
    p.add_argument("--spp", type=int, default=defaults.spp)
    p.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=defaults.denoise)
    p.add_argument("--objects", type=int, nargs=2, default=defaults.num_objects, metavar=("MIN", "MAX"))
    p.add_argument("--scenes-per-shard", type=int, default=defaults.scenes_per_shard)
    p.add_argument("--backend", default=None)
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.scenes < 1 or args.scenes_per_shard < 1 or args.workers < 1:
        p.error("--scenes, --scenes-per-shard and --workers must be >= 1")
    lo, hi = args.objects
    if not 1 <= lo <= hi <= defaults.max_objects:
        p.error(f"--objects must satisfy 1 <= MIN <= MAX <= {defaults.max_objects}, got {lo} {hi}")
    config = SegmentationDataConfig(split=args.split, categories=tuple(args.categories), seed=args.seed,
                                    width=args.size[0], height=args.size[1], num_objects=(lo, hi), spp=args.spp,
                                    denoise=args.denoise, scenes_per_shard=args.scenes_per_shard)
    out = args.out if args.out is not None else config.default_out()
    try:
        manifest = generate(config, args.scenes, out, args.workers, args.backend, not args.no_progress)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from err
    print(f"{sum(s['samples'] for s in manifest['shards'])} scenes in {len(manifest['shards'])} shards under "
          f"{out} ({manifest['seconds']:.0f} s this run)")
    return manifest


if __name__ == "__main__":
    main()
