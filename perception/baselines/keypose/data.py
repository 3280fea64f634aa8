"""KeyPose training samples from crop shards: stacked stereo crops and per-keypoint targets.

A sample: 'stereo' (6, S, S) float32 ([left, right] normalised, one colour jitter for both),
'uv' (K_max, 2) left-crop (x, y), 'disparity' (K_max,) crop disparity (crop pixels),
'points' (K_max, 3) camera keypoints (m), 'valid' (K_max,) bool (the category's keypoints),
'category', 'crop_left', 'crop_right', 'K', 'baseline'. Keypoints are the instance's
(`keypoints.keypoints_of`) posed by the stored R, t (the yaw of symmetric objects is already
canonicalised by the shards).
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from assets import CATEGORIES
from perception.baselines.crop_shards import crop_stream
from perception.baselines.keypose.keypoints import MAX_KEYPOINTS, keypoints_of
from perception.baselines.keypose.config import KeyPoseConfig
from perception.baselines.shard_stream import ShardStream
from perception.baselines.keypose.stereo_keypoints import project_to_crops
from perception.stereopose.preprocess import colour_jitter, normalize_rgb, resize_rgb_area
from perception.stereopose.shards import Manifest, read_manifest


def stereo_input(left: np.ndarray, right: np.ndarray, config: KeyPoseConfig, rng: np.random.Generator | None = None,
                 jitter: bool = False) -> np.ndarray:
    """(S, S, 3) uint8 crops -> (6, S', S') float32 network input (area-resized to the model size)."""
    s, d = config.model.crop_size, config.data
    images = [resize_rgb_area(x, s).astype(np.float32) / 255.0 for x in (left, right)]
    if jitter:
        images = colour_jitter(images, rng, d.jitter, d.jitter, d.jitter, d.jitter_noise)
    return np.concatenate([normalize_rgb(x, d.rgb_mean, d.rgb_std) for x in images], axis=0)


def prepare_keypose_sample(arrays: dict[str, np.ndarray], i: int, rng: np.random.Generator, config: KeyPoseConfig,
                           split: str, augment: bool) -> dict[str, np.ndarray]:
    """Training sample i of a decoded crop shard of `split` (see the module docstring)."""
    category = int(arrays["category"][i])
    local = keypoints_of(CATEGORIES[category], split, int(arrays["instance"][i]))
    R, t = arrays["R"][i].astype(np.float64), arrays["t"][i].astype(np.float64)
    camera = local @ R.T + t
    s = config.model.crop_size
    uv, disparity = project_to_crops(camera, arrays["K"][i], float(arrays["baseline"][i]), arrays["crop_left"][i],
                                     arrays["crop_right"][i], s)
    k = len(local)
    sample = {"stereo": stereo_input(arrays["left_rgb"][i], arrays["right_rgb"][i], config, rng, augment),
              "uv": np.zeros((MAX_KEYPOINTS, 2), np.float32), "disparity": np.zeros(MAX_KEYPOINTS, np.float32),
              "points": np.zeros((MAX_KEYPOINTS, 3), np.float32), "valid": np.arange(MAX_KEYPOINTS) < k}
    sample["uv"][:k], sample["disparity"][:k], sample["points"][:k] = uv, disparity, camera
    for key in ("category", "crop_left", "crop_right", "K", "baseline", "R", "t", "extents"):
        sample[key] = arrays[key][i]
    return sample


def keypose_stream(root: str | Path, config: KeyPoseConfig, seed: int = 0, augment: bool = False,
                   shuffle: bool = True, repeat: bool = False, start_epoch: int = 0,
                   max_samples: int | None = None) -> tuple[ShardStream, Manifest]:
    """(ShardStream of KeyPose samples, manifest) of a crop-shard directory."""
    split = read_manifest(root).split
    prepare = partial(prepare_keypose_sample, config=config, split=split, augment=augment)
    return crop_stream(root, prepare, False, seed, shuffle, repeat, start_epoch, config.data.shards_in_memory,
                       max_samples)
