"""Streaming loader over `stereopose-shards-v1` directories.

    ds = ShardDataset("data/train", cfg, seed=0, shuffle=True, augment=True, repeat=True)
    loader = make_loader(ds, batch_size=16, workers=1)
    batch = next(iter(loader))          # dict of tensors, see `collate`

Determinism: the shard order of epoch e comes from Generator(seed, e); the sample order inside a
group of shards from Generator(seed, e, first shard); each sample's pixel draw and jitter from
Generator(seed, e, shard, index). So a fixed seed yields the same samples whatever the worker
count (only their interleaving across workers differs). No global RNG is touched.

With `data.categories` the dataset is the samples of those categories alone (`select_categories`:
only each shard's 'category' array is read to find them); its `manifest` then counts only them.
"""
from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
from torch.utils.data import IterableDataset

from assets import CATEGORIES
from perception.stereopose.config import StereoPoseConfig, check_categories
from perception.stereopose.preprocess import (colour_jitter, nearest_source_index, normalize_rgb,
                                              pixels_to_uv, resize_rgb_area, sample_mask_pixels)
from perception.stereopose.shards import NOCS_DIVISOR, Manifest, ShardInfo, load_shard, read_manifest
from perception.stereopose.yaw import CANONICAL_CATEGORY, canonicalise_sample
from perception.training.batches import collate, epochs, make_loader  # noqa: F401  (collate, make_loader: the loader of these samples)

VIEWS = ("left", "right")
SURFACES = ("front", "back")
PASSTHROUGH = ("category", "instance", "scene", "slot", "R", "t", "extents", "nocs_scale", "handle_visible",
               "crop_left", "crop_right", "K", "baseline")


def prepare_sample(arrays: dict[str, np.ndarray], i: int, config: StereoPoseConfig, rng: np.random.Generator,
                   augment: bool) -> dict[str, np.ndarray]:
    """Model-ready sample i of a decoded shard.

    Returns '{view}_rgb' (3, S', S') float32 normalised, '{view}_uv' (M, 2) crop coords of the sampled
    mask pixels, '{view}_{surface}' (M, 3) float32 NOCS targets there, 'model_points' (1024, 3)
    float32 and the pass-through fields (category, R, t, K, crop boxes, ...). Masks and NOCS are
    resized by nearest pixel centre, RGB by area, when S' differs from the stored S. With
    `model.yaw_head`, mug targets, model points and R are turned to the canonical yaw and
    'yaw' (float32, radians) / 'yaw_valid' (bool, mugs only) are added.
    """
    m, d = config.model, config.data
    src = arrays["left_rgb"].shape[1]
    idx = nearest_source_index(src, m.crop_size)
    rgbs = [resize_rgb_area(arrays[f"{v}_rgb"][i], m.crop_size).astype(np.float32) / 255.0 for v in VIEWS]
    if augment:
        rgbs = colour_jitter(rgbs, rng, d.jitter_brightness, d.jitter_contrast, d.jitter_saturation, d.jitter_noise)
    sample: dict[str, np.ndarray] = {}
    for view, rgb in zip(VIEWS, rgbs):
        mask = arrays[f"{view}_mask"][i][np.ix_(idx, idx)]
        pixels = sample_mask_pixels(mask, m.n_sample_points, rng)
        rows, cols = idx[pixels[:, 0]], idx[pixels[:, 1]]
        sample[f"{view}_rgb"] = normalize_rgb(rgb, d.rgb_mean, d.rgb_std)
        sample[f"{view}_uv"] = pixels_to_uv(pixels)
        for surface in SURFACES:
            sample[f"{view}_{surface}"] = arrays[f"{view}_{surface}"][i][rows, cols].astype(np.float32) / NOCS_DIVISOR
    sample["model_points"] = arrays["model_points"][i].astype(np.float32)
    for key in PASSTHROUGH:
        sample[key] = arrays[key][i]
    if m.yaw_head:
        is_mug = int(sample["category"]) == CATEGORIES.index(CANONICAL_CATEGORY)
        if is_mug:
            canonicalise_sample(sample, tuple(f"{v}_{s}" for v in VIEWS for s in SURFACES))
        else:
            sample["yaw"] = np.float32(0.0)
        sample["yaw_valid"] = np.bool_(is_mug)
    return sample


def resized_mask_pixels(arrays: dict[str, np.ndarray], i: int, crop_size: int) -> int:
    """Fewest mask pixels over both views of sample i at the model's crop size."""
    idx = nearest_source_index(arrays["left_rgb"].shape[1], crop_size)
    return min(int(arrays[f"{v}_mask"][i][np.ix_(idx, idx)].sum()) for v in VIEWS)


@dataclasses.dataclass(frozen=True)
class KeptSamples:
    """The samples of one shard file that a dataset uses."""

    stored: int
    """Samples in the file (what its manifest entry says)."""
    indices: tuple[int, ...]
    """Their indices in the file, ascending."""


def shard_categories(shard: ShardInfo) -> np.ndarray:
    """The (n,) category ids of a shard, read without decoding its images."""
    with np.load(shard.path) as data:
        if "category" not in data.files:
            raise ValueError(f"{shard.path}: missing arrays ['category']")
        ids = np.asarray(data["category"])
    if ids.shape != (shard.samples,):
        raise ValueError(f"{shard.path}: category must be ({shard.samples},), got {ids.shape}")
    return ids


def select_categories(manifest: Manifest, categories: tuple[str, ...]) -> tuple[Manifest, tuple[KeptSamples, ...]]:
    """(`manifest` restricted to the samples of `categories`, each of its shards' kept samples).

    Empty `categories`: the manifest as it is, every sample kept. Otherwise shards without such a
    sample are dropped, each shard entry's `samples` counts its kept ones, and the raw manifest
    (train.json's data spec) records the filter: its `categories` are the kept ones, with
    `stored_categories` and `stored_samples` of the directory. ValueError when nothing is left.
    """
    if not categories:
        return manifest, tuple(KeptSamples(s.samples, tuple(range(s.samples))) for s in manifest.shards)
    check_categories(categories)
    wanted = [CATEGORIES.index(c) for c in categories]
    shards, kept = [], []
    for shard in manifest.shards:
        indices = tuple(int(i) for i in np.flatnonzero(np.isin(shard_categories(shard), wanted)))
        if indices:
            shards.append(dataclasses.replace(shard, samples=len(indices)))
            kept.append(KeptSamples(shard.samples, indices))
    if not shards:
        raise ValueError(f"{manifest.root}: no samples of data.categories {list(categories)} "
                         f"(its manifest lists {', '.join(manifest.categories)})")
    raw = {**manifest.raw, "categories": list(categories), "stored_categories": list(manifest.categories),
           "stored_samples": manifest.samples}
    return dataclasses.replace(manifest, categories=tuple(categories), shards=tuple(shards), raw=raw), tuple(kept)


class ShardDataset(IterableDataset):
    """Streams samples of a shard directory (see the module docstring for determinism).

    Workers split the shards of each epoch (or, with fewer shards than workers, the samples);
    `config.data.shards_in_memory` shards are decoded and mixed at a time. Samples whose mask
    has fewer than `config.data.min_mask_pixels` pixels in either view are skipped with a warning.
    `repeat=True` loops over epochs forever; `max_samples` caps one pass (per worker). `manifest`
    is the directory's restricted to `config.data.categories` (`select_categories`), so
    `manifest.samples` is what one epoch offers (before the mask filter).
    """

    def __init__(self, root: str | Path, config: StereoPoseConfig, seed: int = 0, shuffle: bool = True,
                 augment: bool = False, repeat: bool = False, start_epoch: int = 0, max_samples: int | None = None):
        super().__init__()
        self.manifest, self.kept = select_categories(read_manifest(root), tuple(config.data.categories))
        self.config, self.seed, self.shuffle, self.augment = config, int(seed), shuffle, augment
        self.repeat, self.start_epoch, self.max_samples = repeat, int(start_epoch), max_samples

    def __iter__(self):
        return epochs(self._epoch, self.start_epoch, self.repeat, self.max_samples)

    def _epoch(self, epoch: int, worker: int, workers: int):
        shards = self.manifest.shards
        order = list(range(len(shards)))
        if self.shuffle:
            order = list(np.random.default_rng([self.seed, epoch]).permutation(len(shards)))
        split_samples = len(shards) < workers
        mine = order if split_samples else order[worker::workers]
        group_size = max(1, self.config.data.shards_in_memory)
        for start in range(0, len(mine), group_size):
            group = [int(g) for g in mine[start:start + group_size]]
            decoded = {g: load_shard(shards[g].path, self.manifest.crop_size, self.kept[g].stored) for g in group}
            items = [(g, i) for g in group for k, i in enumerate(self.kept[g].indices)
                     if not split_samples or k % workers == worker]
            if self.shuffle:
                perm = np.random.default_rng([self.seed, epoch, group[0], 1]).permutation(len(items))
                items = [items[k] for k in perm]
            yield from self._samples(decoded, items, epoch)

    def _samples(self, decoded: dict, items: list[tuple[int, int]], epoch: int):
        crop, skipped = self.config.model.crop_size, {}
        for g, i in items:
            arrays = decoded[g]
            if resized_mask_pixels(arrays, i, crop) < self.config.data.min_mask_pixels:
                skipped[g] = skipped.get(g, 0) + 1
                continue
            category = int(arrays["category"][i])
            if not 0 <= category < len(CATEGORIES):
                raise ValueError(f"{self.manifest.shards[g].path}: sample {i} has category id {category}")
            rng = np.random.default_rng([self.seed, epoch, g, i])
            yield prepare_sample(arrays, i, self.config, rng, self.augment)
        for g, n in skipped.items():
            warnings.warn(f"{self.manifest.shards[g].path.name}: skipped {n} samples with masks under "
                          f"{self.config.data.min_mask_pixels} pixels", stacklevel=2)

