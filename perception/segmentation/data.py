"""Model-ready views from `segmentation-shards-v1` scenes.

    stream = segmentation_stream("path/to/shards", cfg.data, boundary_radius=1, seed=0, augment=True, repeat=True)

A sample is one view of a scene (training: left or right at random; validation: left for even
scene indices, right for odd): 'rgb' (3, H, W) float32 normalised, 'classes' (H, W) int64
(0 background, 1 + category id), 'boundary' (H, W) float32 (1 on instance-boundary pixels).
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from perception.baselines.shard_stream import ShardStream
from perception.segmentation.config import SegmenterDataConfig
from perception.segmentation.shards import load_segmentation_shard, read_segmentation_manifest
from perception.segmentation.targets import boundary_map, class_map
from perception.crops import crop_window
from perception.stereopose.preprocess import colour_jitter, normalize_rgb


def prepare_view(arrays: dict[str, np.ndarray], i: int, rng: np.random.Generator, config: SegmenterDataConfig,
                 boundary_radius: int, augment: bool) -> dict[str, np.ndarray]:
    """One view of scene i of a decoded shard as a sample (see the module docstring); augmentation
    is a colour jitter + noise, a horizontal flip and a random crop (`config.train_crop`)."""
    right = bool(rng.random() < 0.5) if augment else bool(int(arrays["scene"][i]) % 2)
    side = "right" if right else "left"
    rgb = arrays[f"{side}_rgb"][i].astype(np.float32) / 255.0
    mask = arrays[f"{side}_mask"][i]
    classes = class_map(mask, arrays["category"][i])
    boundary = boundary_map(mask, boundary_radius)
    if augment:
        rgb = colour_jitter([rgb], rng, config.jitter, config.jitter, config.jitter, config.jitter_noise)[0]
        if config.flip and rng.random() < 0.5:
            rgb, classes, boundary = rgb[:, ::-1], classes[:, ::-1], boundary[:, ::-1]
        if config.train_crop[0] > 0 and config.train_crop[1] > 0:
            x0, y0 = crop_window(classes > 0, config.train_crop, rng, config.object_crop_probability)
            w, h = config.train_crop
            rgb, classes, boundary = (a[y0:y0 + h, x0:x0 + w] for a in (rgb, classes, boundary))
    return {"rgb": normalize_rgb(rgb, config.rgb_mean, config.rgb_std),
            "classes": np.ascontiguousarray(classes, np.int64),
            "boundary": np.ascontiguousarray(boundary, np.float32)}


def segmentation_stream(root: str | Path, config: SegmenterDataConfig, boundary_radius: int, seed: int = 0,
                        augment: bool = False, shuffle: bool = True, repeat: bool = False, start_epoch: int = 0,
                        max_samples: int | None = None) -> ShardStream:
    """A ShardStream of prepared views of a shard directory."""
    m = read_segmentation_manifest(root)
    load = partial(load_segmentation_shard, height=m.height, width=m.width, max_objects=m.max_objects)
    prepare = partial(prepare_view, config=config, boundary_radius=boundary_radius, augment=augment)
    return ShardStream(list(m.shards), load, prepare, seed=seed, shuffle=shuffle, repeat=repeat,
                       start_epoch=start_epoch, shards_in_memory=config.shards_in_memory, max_samples=max_samples)
