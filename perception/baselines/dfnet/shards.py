"""The `depth-completion-shards-v1` format: full frames for depth completion (TransCG-style).

A directory holds `manifest.json` and `shard-XXXXX.npz` files (np.savez_compressed), each with n
frames at the stored resolution H x W (`DEPTH_FIELDS`). Depths are metres, 0 = no value:
`raw_depth` is the active-stereo sensor's reading, `gt_depth` the exact z of the first surface
(glass included). `category[k, i - 1]` is the category id of slot i of frame k (−1 = empty), so
`instance_mask == i` selects one object. `K` is the intrinsics at the stored resolution.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.training.shard_format import FrameManifest, empty_arrays, load_arrays, read_frame_manifest
from perception.training.shard_writer import write_npz

FORMAT = "depth-completion-shards-v1"

DEPTH_FIELDS: dict[str, tuple[tuple[str, ...], str]] = {
    "rgb": (("n", "H", "W", "3"), "uint8"),
    "raw_depth": (("n", "H", "W"), "float32"),
    "gt_depth": (("n", "H", "W"), "float32"),
    "instance_mask": (("n", "H", "W"), "uint8"),
    "category": (("n", "K_max"), "int64"),
    "K": (("n", "3", "3"), "float32"),
    "scene": (("n",), "int64"),
}
"""Array name -> (symbolic shape, dtype)."""


def read_depth_manifest(root: str | Path) -> FrameManifest:
    """Parse DIR/manifest.json of this format; FileNotFoundError / ValueError naming the problem."""
    return read_frame_manifest(root, FORMAT, "python -m perception.baselines.dfnet.datagen")


def _sizes(height: int, width: int, max_objects: int) -> dict[str, int]:
    return {"H": height, "W": width, "K_max": max_objects}


def load_depth_shard(path: str | Path, expected: int | None, height: int, width: int,
                     max_objects: int) -> dict[str, np.ndarray]:
    """Decode one shard, checking every field's shape and dtype."""
    return load_arrays(path, DEPTH_FIELDS, _sizes(height, width, max_objects), expected, "frames")


def write_depth_shard(path: Path, frames: list[dict[str, np.ndarray]], height: int, width: int,
                      max_objects: int) -> int:
    """Stack frames and write them atomically; returns the frame count."""
    if frames:
        arrays = {k: np.stack([f[k] for f in frames]).astype(DEPTH_FIELDS[k][1]) for k in DEPTH_FIELDS}
    else:
        arrays = empty_arrays(DEPTH_FIELDS, _sizes(height, width, max_objects))
    write_npz(path, arrays)
    return len(frames)
