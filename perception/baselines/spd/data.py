"""SPD samples: the network input from one object's crops, and training samples from crop shards.

`spd_input` is shared by training and the estimator: RGB crop (S', S', 3) uint8, mask (S', S')
bool, depth (S', S') metres (0 = none), crop box (u0, v0, size), K -> 'rgb' (3, S', S'),
'uv' (n, 2), 'points' (n, 3) normalised, 'centre' (3,), 'points_camera' (n, 3), 'pixels' (n, 2).
Training samples add 'nocs' (n, 3) targets (the stored front NOCS of the chosen pixels),
'model_points' (1024, 3), 'category' and the pose; their depth is the exact `left_depth`,
corrupted by `depth_augment.corrupt_depth`.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from perception.baselines.crop_points import normalise_points, object_points
from perception.baselines.crop_shards import crop_stream
from perception.baselines.spd.depth_augment import corrupt_depth
from perception.baselines.shard_stream import ShardStream
from perception.baselines.spd.config import SPDConfig
from perception.stereopose.preprocess import colour_jitter, nearest_source_index, normalize_rgb, resize_rgb_area
from perception.stereopose.shards import NOCS_DIVISOR, Manifest


def spd_input(rgb: np.ndarray, mask: np.ndarray, depth: np.ndarray, box: np.ndarray, K: np.ndarray,
              config: SPDConfig, rng: np.random.Generator, jitter: bool = False) -> dict[str, np.ndarray] | None:
    """The network input for one object (see the module docstring); None with too few depth pixels."""
    m, d = config.model, config.data
    picked = object_points(depth, mask, box, K, m.n_points, rng, d.min_points)
    if picked is None:
        return None
    image = rgb.astype(np.float32) / 255.0
    if jitter:
        image = colour_jitter([image], rng, d.jitter, d.jitter, d.jitter, d.jitter_noise)[0]
    points, centre = normalise_points(picked["points"], m.point_unit)
    return {"rgb": normalize_rgb(image, d.rgb_mean, d.rgb_std), "uv": picked["uv"], "points": points,
            "centre": centre.astype(np.float32), "points_camera": picked["points"].astype(np.float32),
            "pixels": picked["pixels"], "valid_pixels": picked["valid_pixels"]}


def resize_crops(arrays: dict[str, np.ndarray], i: int, size: int) -> dict[str, np.ndarray]:
    """Left RGB (area), mask, depth and front NOCS (nearest pixel centre) of sample i at `size`."""
    idx = nearest_source_index(arrays["left_rgb"].shape[1], size)
    grid = np.ix_(idx, idx)
    return {"rgb": resize_rgb_area(arrays["left_rgb"][i], size), "mask": arrays["left_mask"][i][grid],
            "depth": arrays["left_depth"][i][grid], "nocs": arrays["left_front"][i][grid]}


def prepare_spd_sample(arrays: dict[str, np.ndarray], i: int, rng: np.random.Generator, config: SPDConfig,
                       augment: bool) -> dict[str, np.ndarray] | None:
    """Training sample i of a decoded crop shard (with `left_depth`); None if too few points."""
    crops = resize_crops(arrays, i, config.model.crop_size)
    depth = corrupt_depth(crops["depth"], crops["mask"], rng, config.data) if augment else crops["depth"]
    sample = spd_input(crops["rgb"], crops["mask"], depth, arrays["crop_left"][i], arrays["K"][i], config, rng,
                       jitter=augment)
    if sample is None:
        return None
    rows, cols = sample.pop("pixels").T
    sample["nocs"] = crops["nocs"][rows, cols].astype(np.float32) / NOCS_DIVISOR
    sample["model_points"] = arrays["model_points"][i].astype(np.float32)
    for key in ("category", "R", "t", "nocs_scale", "extents"):
        sample[key] = arrays[key][i]
    return sample


def spd_stream(root: str | Path, config: SPDConfig, seed: int = 0, augment: bool = False, shuffle: bool = True,
               repeat: bool = False, start_epoch: int = 0,
               max_samples: int | None = None) -> tuple[ShardStream, Manifest]:
    """(ShardStream of SPD training samples, manifest) of a crop-shard directory."""
    prepare = partial(prepare_spd_sample, config=config, augment=augment)
    return crop_stream(root, prepare, True, seed, shuffle, repeat, start_epoch, config.data.shards_in_memory,
                       max_samples)
