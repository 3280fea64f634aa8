"""Model-ready depth-completion samples from `depth-completion-shards-v1` frames.

    stream = depth_stream("data/depth_train", cfg.data, seed=0, augment=True, repeat=True)

A sample: 'rgb' (3, H, W) float32 normalised, 'raw' and 'gt' (1, H, W) float32 metres (0 = no
value), 'objects' (H, W) bool (any object pixel), 'K' (3, 3) float32.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from perception.baselines.dfnet.shards import load_depth_shard, read_depth_manifest
from perception.baselines.dfnet.config import DepthDataConfig
from perception.baselines.shard_stream import ShardStream
from perception.crops import crop_window
from perception.stereopose.preprocess import colour_jitter, normalize_rgb


def flip_intrinsics(K: np.ndarray, width: int) -> np.ndarray:
    """K of the horizontally mirrored image (pixel centres at integers): cx -> (W - 1) - cx."""
    out = np.array(K, np.float32)
    out[0, 2] = (width - 1) - out[0, 2]
    return out


def prepare_depth_frame(arrays: dict[str, np.ndarray], i: int, rng: np.random.Generator,
                        config: DepthDataConfig, augment: bool) -> dict[str, np.ndarray]:
    """Frame i of a decoded shard as a sample (see the module docstring); augmentation is a
    colour jitter + noise, if enabled a horizontal flip with mirrored intrinsics, and a random
    crop (`config.train_crop`) with shifted intrinsics."""
    rgb = arrays["rgb"][i].astype(np.float32) / 255.0
    raw, gt = arrays["raw_depth"][i], arrays["gt_depth"][i]
    objects = arrays["instance_mask"][i] > 0
    K = arrays["K"][i].astype(np.float32)
    if augment:
        rgb = colour_jitter([rgb], rng, config.jitter, config.jitter, config.jitter, config.jitter_noise)[0]
        if config.flip and rng.random() < 0.5:
            rgb, raw, gt, objects = rgb[:, ::-1], raw[:, ::-1], gt[:, ::-1], objects[:, ::-1]
            K = flip_intrinsics(K, rgb.shape[1])
        if config.train_crop[0] > 0 and config.train_crop[1] > 0:
            x0, y0 = crop_window(objects, config.train_crop, rng, config.object_crop_probability)
            w, h = config.train_crop
            rgb, raw, gt, objects = (a[y0:y0 + h, x0:x0 + w] for a in (rgb, raw, gt, objects))
            K = np.array(K, np.float32)
            K[0, 2] -= x0
            K[1, 2] -= y0
    return {"rgb": normalize_rgb(rgb, config.rgb_mean, config.rgb_std),
            "raw": np.ascontiguousarray(raw, np.float32)[None], "gt": np.ascontiguousarray(gt, np.float32)[None],
            "objects": np.ascontiguousarray(objects), "K": K}


def depth_stream(root: str | Path, config: DepthDataConfig, seed: int = 0, augment: bool = False,
                 shuffle: bool = True, repeat: bool = False, start_epoch: int = 0,
                 max_samples: int | None = None) -> ShardStream:
    """A ShardStream of prepared frames of a shard directory."""
    m = read_depth_manifest(root)
    load = partial(load_depth_shard, height=m.height, width=m.width, max_objects=m.max_objects)
    prepare = partial(prepare_depth_frame, config=config, augment=augment)
    return ShardStream(list(m.shards), load, prepare, seed=seed, shuffle=shuffle, repeat=repeat,
                       start_epoch=start_epoch, shards_in_memory=config.shards_in_memory, max_samples=max_samples)
