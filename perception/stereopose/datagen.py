"""Render StereoPose training/evaluation data into `stereopose-shards-v1` shards.

    python -m perception.stereopose.datagen --split train --categories bottle cup mug --scenes 2000 \
        --out data/stereopose_train --workers 2

Scene i is a pure function of (--seed, i); shard k holds the samples of scenes
[k * scenes_per_shard, (k + 1) * scenes_per_shard). Written by `perception.training.shard_writer`:
an interrupted run resumes where it stopped (finished shards are skipped) and gives the same data.
"""
from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

import numpy as np

from assets import CATEGORIES
from perception.stereopose.crop_samples import DatagenConfig, SceneWorker, stack_samples
from perception.stereopose.shards import FORMAT, SHARD_FIELDS
from perception.training.shard_format import empty_arrays
from perception.training.shard_writer import ShardJob, write_npz, write_shards


def empty_shard(crop_size: int) -> dict[str, np.ndarray]:
    """Zero-sample arrays of every field (a shard whose scenes yielded no object)."""
    return empty_arrays(dict(SHARD_FIELDS, left_depth=(("n", "S", "S"), "float32")), {"S": crop_size})


def write_shard(path: Path, samples: list[dict], crop_size: int) -> int:
    """Write samples (in (scene, slot) order) atomically; returns the sample count."""
    ordered = sorted(samples, key=lambda s: (int(s["scene"]), int(s["slot"])))
    write_npz(path, stack_samples(ordered) if ordered else empty_shard(crop_size))
    return len(samples)


def generate(config: DatagenConfig, scenes: int, out: Path, workers: int = 1, backend: str | None = None) -> dict:
    """Render `scenes` scenes into shards under `out`, skipping finished shards; returns the manifest."""
    header = {"format": FORMAT, "crop_size": config.crop_size, "split": config.split,
              "categories": list(config.categories), "seed": config.seed, "generator": config.record()}
    job = ShardJob(Path(out), scenes, config.scenes_per_shard, partial(SceneWorker, config, backend),
                   SceneWorker.scene, partial(write_shard, crop_size=config.crop_size), header,
                   f"datagen {config.split}", "scene")
    return write_shards(job, workers)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="train", choices=("train", "test"))
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES),
                        help="categories drawn from; one named twice is drawn twice as often (e.g. mug mug)")
    parser.add_argument("--scenes", type=int, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--crop-size", type=int, default=DatagenConfig.crop_size)
    parser.add_argument("--spp", type=int, default=DatagenConfig.spp)
    parser.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=DatagenConfig.denoise,
                        help="denoise the RGB views as the env does (default: on)")
    parser.add_argument("--objects", type=int, nargs=2, default=DatagenConfig.num_objects, metavar=("MIN", "MAX"))
    parser.add_argument("--scenes-per-shard", type=int, default=DatagenConfig.scenes_per_shard)
    parser.add_argument("--backend", default=None)
    args = parser.parse_args(argv)
    config = DatagenConfig(split=args.split, categories=tuple(args.categories), seed=args.seed,
                           crop_size=args.crop_size, spp=args.spp, denoise=args.denoise, num_objects=tuple(args.objects),
                           scenes_per_shard=args.scenes_per_shard)
    manifest = generate(config, args.scenes, args.out, args.workers, args.backend)
    samples = sum(s["samples"] for s in manifest["shards"])
    print(f"{samples} samples from {args.scenes} scenes in {len(manifest['shards'])} shards under {args.out} "
          f"({manifest['seconds']:.0f} s this run)")


if __name__ == "__main__":
    main()
