"""The `depth-completion-shards-v1` format: full frames for depth completion (TransCG-style).

A directory holds `manifest.json` and `shard-XXXXX.npz` files (np.savez_compressed), each with n
frames at the stored resolution H x W (`DEPTH_FIELDS`). Depths are metres, 0 = no value:
`raw_depth` is the active-stereo sensor's reading, `gt_depth` the exact z of the first surface
(glass included). `category[k, i - 1]` is the category id of slot i of frame k (−1 = empty), so
`instance_mask == i` selects one object. `K` is the intrinsics at the stored resolution.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.training.shard_format import data_spec, empty_arrays, load_arrays, read_manifest_json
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


@dataclass(frozen=True)
class DepthManifest:
    """A parsed manifest.json."""

    root: Path
    width: int
    height: int
    max_objects: int
    split: str
    shards: tuple[tuple[Path, int], ...]
    raw: dict

    @property
    def samples(self) -> int:
        return sum(n for _, n in self.shards)

    def spec(self) -> dict:
        """The data spec for train.json: the manifest without its shard list, plus totals."""
        return data_spec(self.raw, self.root, len(self.shards), self.samples)


def read_depth_manifest(root: str | Path) -> DepthManifest:
    """Parse DIR/manifest.json; FileNotFoundError / ValueError naming the problem."""
    root = Path(root)
    path, raw = read_manifest_json(root, FORMAT, ("width", "height", "max_objects", "split"),
                                   "python -m perception.baselines.dfnet.datagen")
    shards = [(root / e["file"], int(e["samples"])) for e in raw["shards"] if int(e["samples"]) > 0]
    if not shards:
        raise ValueError(f"{path}: lists no non-empty shard")
    return DepthManifest(root, int(raw["width"]), int(raw["height"]), int(raw["max_objects"]), str(raw["split"]),
                         tuple(shards), raw)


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
