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
from perception.stereopose.preprocess import colour_jitter, normalize_rgb


def crop_origin(objects: np.ndarray, size: tuple[int, int], rng: np.random.Generator,
                object_probability: float) -> tuple[int, int]:
    """Top-left (x0, y0) of a (W, H) = `size` window inside the frame, centred on a random object
    pixel (clipped to the frame) with probability `object_probability`, else uniform."""
    w, h = size
    frame_h, frame_w = objects.shape
    if w > frame_w or h > frame_h:
        raise ValueError(f"training crop {w}x{h} exceeds the {frame_w}x{frame_h} views")
    ys, xs = np.nonzero(objects)
    if len(ys) and rng.random() < object_probability:
        k = rng.integers(len(ys))
        x0, y0 = int(xs[k]) - w // 2, int(ys[k]) - h // 2
    else:
        x0, y0 = int(rng.integers(frame_w - w + 1)), int(rng.integers(frame_h - h + 1))
    return int(np.clip(x0, 0, frame_w - w)), int(np.clip(y0, 0, frame_h - h))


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
            x0, y0 = crop_origin(classes > 0, config.train_crop, rng, config.object_crop_probability)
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
