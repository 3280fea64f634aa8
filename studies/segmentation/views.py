"""Stereo scenes with ground truth for the segmenter studies, from the scene cache (env scenes at
the benchmark's resolution) or from segmentation shards (validation streams).

    for scene in cached_scenes(source, count): ...        # StereoScene
    for scene in shard_scenes("path/to/shards"): ...
    truth = view_truth(scene.left_mask, scene.category, min_pixels=100)

An object is ignored in a view (a COCO crowd region) when it has fewer than `min_pixels` pixels
there; the benchmark evaluates an object only with at least 100 pixels at 640 x 480 in both views,
and the threshold scales with the view's area.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

BENCH_MIN_PIXELS = 100
"""The benchmark's min_visible_pixels (eval.bench.config) at 640 x 480."""


@dataclass
class StereoScene:
    """One stereo pair with its instance masks and slot categories (the env's observation fields)."""

    index: int
    left_rgb: np.ndarray
    right_rgb: np.ndarray
    left_mask: np.ndarray
    right_mask: np.ndarray
    category: np.ndarray
    K: np.ndarray
    baseline: float


@dataclass
class ViewTruth:
    """Ground truth of one view: (N, H, W) masks of the slots with pixels, their categories,
    their slots and whether each is ignored."""

    masks: np.ndarray
    categories: np.ndarray
    slots: np.ndarray
    ignore: np.ndarray


def min_pixels_for(shape: tuple[int, int], at_640x480: int = BENCH_MIN_PIXELS) -> int:
    """The pixel threshold of a (H, W) view equivalent to `at_640x480` at 640 x 480."""
    return max(1, int(round(at_640x480 * shape[0] * shape[1] / (640 * 480))))


def view_truth(mask: np.ndarray, category: np.ndarray, min_pixels: int) -> ViewTruth:
    """The slots of `category` with at least one pixel in `mask`."""
    counts = np.bincount(mask.ravel(), minlength=len(category) + 1)
    slots = [s for s in range(1, len(category) + 1) if category[s - 1] >= 0 and counts[s] > 0]
    h, w = mask.shape
    return ViewTruth(masks=np.array([mask == s for s in slots], bool).reshape(len(slots), h, w),
                     categories=np.array([category[s - 1] for s in slots], np.int64), slots=np.array(slots, np.int64),
                     ignore=np.array([counts[s] < min_pixels for s in slots], bool))


def from_observation(index: int, obs: dict) -> StereoScene:
    return StereoScene(index, obs["left_rgb"], obs["right_rgb"], obs["instance_mask"], obs["instance_mask_right"],
                       np.asarray(obs["category"]), np.asarray(obs["K"]), float(np.ravel(obs["baseline"])[0]))


def cached_scenes(source, count: int) -> Iterator[StereoScene]:
    """Scenes 0..count-1 of a `studies.scene_cache.SceneSource`, rendered once and cached."""
    from studies.scene_cache import SceneCache

    cache = SceneCache(source)
    try:
        for i in range(count):
            obs, _ = cache.scene(i)
            yield from_observation(i, obs)
    finally:
        cache.close()


def shard_scenes(root: str | Path, count: int | None = None) -> Iterator[StereoScene]:
    """The scenes of a `segmentation-shards-v1` directory, in shard order (the first `count`)."""
    from perception.segmentation.shards import load_segmentation_shard, read_segmentation_manifest

    m = read_segmentation_manifest(root)
    done = 0
    for path, n in m.shards:
        a = load_segmentation_shard(path, n, m.height, m.width, m.max_objects)
        for i in range(n):
            if count is not None and done >= count:
                return
            yield StereoScene(int(a["scene"][i]), a["left_rgb"][i], a["right_rgb"][i], a["left_mask"][i],
                              a["right_mask"][i], a["category"][i], a["K"][i].astype(np.float64),
                              float(a["baseline"][i]))
            done += 1
