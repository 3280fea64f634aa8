"""The `segmentation-shards-v1` format: stereo views of whole scenes with their instance masks.

A directory holds `manifest.json` and `shard-XXXXX.npz` files (np.savez_compressed), each with n
scenes at H x W (`SEGMENTATION_FIELDS`). `left_mask` / `right_mask` are the env's
`instance_mask` / `instance_mask_right` (0 = none, i = slot i in both views);
`category[k, i - 1]` is the category id of slot i of scene k (−1 = empty); `K` the intrinsics
of both views and `baseline` the stereo baseline (m).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.training.shard_format import FrameManifest, empty_arrays, load_arrays, read_frame_manifest
from perception.training.shard_writer import write_npz

FORMAT = "segmentation-shards-v1"

SEGMENTATION_FIELDS: dict[str, tuple[tuple[str, ...], str]] = {
    "left_rgb": (("n", "H", "W", "3"), "uint8"),
    "right_rgb": (("n", "H", "W", "3"), "uint8"),
    "left_mask": (("n", "H", "W"), "uint8"),
    "right_mask": (("n", "H", "W"), "uint8"),
    "category": (("n", "K_max"), "int64"),
    "K": (("n", "3", "3"), "float32"),
    "baseline": (("n",), "float32"),
    "scene": (("n",), "int64"),
}
"""Array name -> (symbolic shape, dtype)."""


def read_segmentation_manifest(root: str | Path) -> FrameManifest:
    """Parse DIR/manifest.json of this format; FileNotFoundError / ValueError naming the problem."""
    return read_frame_manifest(root, FORMAT, "python -m perception.segmentation.datagen")


def _sizes(height: int, width: int, max_objects: int) -> dict[str, int]:
    return {"H": height, "W": width, "K_max": max_objects}


def load_segmentation_shard(path: str | Path, expected: int | None, height: int, width: int,
                            max_objects: int) -> dict[str, np.ndarray]:
    """Decode one shard, checking every field's shape and dtype."""
    return load_arrays(path, SEGMENTATION_FIELDS, _sizes(height, width, max_objects), expected, "scenes")


def write_segmentation_shard(path: Path, scenes: list[dict[str, np.ndarray]], height: int, width: int,
                             max_objects: int) -> int:
    """Stack scene records and write them atomically; returns the scene count."""
    if scenes:
        arrays = {k: np.stack([s[k] for s in scenes]).astype(SEGMENTATION_FIELDS[k][1]) for k in SEGMENTATION_FIELDS}
    else:
        arrays = empty_arrays(SEGMENTATION_FIELDS, _sizes(height, width, max_objects))
    write_npz(path, arrays)
    return len(scenes)
