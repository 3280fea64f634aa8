"""Render depth-completion frames into `depth-completion-shards-v1` shards.

    python -m perception.baselines.dfnet.datagen --split train --scenes 2000 --out data/depth_train --workers 2
    python -m perception.baselines.dfnet.datagen --split test --scenes 200 --out data/depth_test --workers 2

Frame i is a pure function of (--seed, i); shard k holds frames [k * per, (k + 1) * per).
Written by `perception.training.shard_writer`: an interrupted run resumes where it stopped
(finished shards are skipped) and produces the same data.
"""
from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from assets import CATEGORIES
from perception.baselines.dfnet.frames import FrameConfig, FrameWorker
from perception.baselines.dfnet.shards import FORMAT, write_depth_shard
from perception.training.shard_writer import ShardJob, write_shards

def frame_records(worker: FrameWorker, index: int) -> list[dict]:
    """Item `index` of the shards: the one frame `index`."""
    return [worker.frame(index)]


def manifest_record(config: FrameConfig) -> dict:
    return {"format": FORMAT, "width": config.out_width, "height": config.out_height,
            "max_objects": config.max_objects, "split": config.split, "categories": list(config.categories),
            "seed": config.seed, "generator": config.record()}


def generate(config: FrameConfig, scenes: int, out: Path, workers: int = 1, backend: str | None = None,
             progress: bool = True) -> dict:
    """Render `scenes` frames into shards under `out`, skipping finished shards; returns the manifest."""
    if scenes < 1:
        raise ValueError(f"--scenes must be >= 1, got {scenes}")
    write = partial(write_depth_shard, height=config.out_height, width=config.out_width,
                    max_objects=config.max_objects)
    job = ShardJob(Path(out), scenes, config.scenes_per_shard, partial(FrameWorker, config, backend),
                   frame_records, write, manifest_record(config), f"depth frames {config.split}", "frame")
    return write_shards(job, workers, progress)


def main(argv: list[str] | None = None) -> dict:
    defaults = FrameConfig()
    p = argparse.ArgumentParser(prog="python -m perception.baselines.dfnet.datagen", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--split", default="train", choices=("train", "test"))
    p.add_argument("--categories", nargs="+", default=list(CATEGORIES))
    p.add_argument("--scenes", type=int, required=True, help="number of frames (one per scene)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=int, nargs=2, default=(defaults.width, defaults.height), metavar=("W", "H"),
                   help="render (sensor) resolution")
    p.add_argument("--fx", type=float, default=None, help="focal length (px); default 600 x W / 640 as the env")
    p.add_argument("--out-size", type=int, nargs=2, default=(defaults.out_width, defaults.out_height),
                   metavar=("W", "H"), help="stored resolution")
    p.add_argument("--spp", type=int, default=defaults.spp)
    p.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=defaults.denoise,
                   help="denoise the RGB view as the env does (default: on)")
    p.add_argument("--objects", type=int, nargs=2, default=defaults.num_objects, metavar=("MIN", "MAX"))
    p.add_argument("--scenes-per-shard", type=int, default=defaults.scenes_per_shard)
    p.add_argument("--instances", type=int, default=None, help="instances per category (default: all)")
    p.add_argument("--backend", default=None)
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    width, height = args.size
    config = FrameConfig(split=args.split, categories=tuple(args.categories), seed=args.seed, width=width,
                         height=height, fx=args.fx or 600.0 * width / 640, spp=args.spp, denoise=args.denoise,
                         num_objects=tuple(args.objects), out_width=args.out_size[0], out_height=args.out_size[1],
                         scenes_per_shard=args.scenes_per_shard, instances=args.instances)
    manifest = generate(config, args.scenes, args.out, args.workers, args.backend, not args.no_progress)
    print(f"{sum(s['samples'] for s in manifest['shards'])} frames in {len(manifest['shards'])} shards under "
          f"{args.out} ({manifest['seconds']:.0f} s this run)")
    return manifest


if __name__ == "__main__":
    main()
