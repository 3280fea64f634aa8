"""Reading the crop shards (`stereopose-shards-v1`) with the extra `left_depth` array the RGB-D
baselines train on, and streaming them through `ShardStream`.

`left_depth` (n, S, S) float32 is the exact z-depth of the first surface at the left crop's
pixel centres (0 = nothing hit), written by `python -m perception.stereopose.datagen`.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from perception.baselines.shard_stream import ShardStream
from perception.stereopose.shards import Manifest, load_shard, read_manifest

DEPTH_FIELD = "left_depth"


def load_crop_shard(path: str | Path, expected: int | None, crop_size: int,
                    with_depth: bool = True) -> dict[str, np.ndarray]:
    """StereoPose's checked shard arrays, plus `left_depth` (checked) when `with_depth`."""
    arrays = load_shard(path, crop_size, expected)
    if with_depth:
        with np.load(path) as data:
            if DEPTH_FIELD not in data.files:
                raise ValueError(f"{path}: no {DEPTH_FIELD!r} array; regenerate the shards with the current "
                                 "`python -m perception.stereopose.datagen` (it writes the ground-truth depth crop)")
            depth = data[DEPTH_FIELD]
        n = len(arrays["category"])
        if depth.shape != (n, crop_size, crop_size) or depth.dtype != np.float32:
            raise ValueError(f"{path}: {DEPTH_FIELD} must be ({n}, {crop_size}, {crop_size}) float32, "
                             f"got {depth.shape} {depth.dtype}")
        arrays[DEPTH_FIELD] = depth
    return arrays


def crop_stream(root: str | Path, prepare: Callable, with_depth: bool, seed: int = 0, shuffle: bool = True,
                repeat: bool = False, start_epoch: int = 0, shards_in_memory: int = 2,
                max_samples: int | None = None) -> tuple[ShardStream, Manifest]:
    """(ShardStream over the non-empty shards of a crop-shard directory, its manifest)."""
    manifest = read_manifest(root)
    shards = [(s.path, s.samples) for s in manifest.shards if s.samples > 0]
    if not shards:
        raise ValueError(f"{root}: every shard is empty")
    load = partial(load_crop_shard, crop_size=manifest.crop_size, with_depth=with_depth)
    stream = ShardStream(shards, load, prepare, seed=seed, shuffle=shuffle, repeat=repeat, start_epoch=start_epoch,
                         shards_in_memory=shards_in_memory, max_samples=max_samples)
    return stream, manifest
