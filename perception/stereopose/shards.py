"""The `stereopose-shards-v1` format: manifest reading and shard validation (read side only).

A shard directory holds `manifest.json` and `shard-XXXXX.npz` files (np.savez_compressed) of n
per-object samples with S x S crops; see `SHARD_FIELDS` for every array's shape and dtype.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.training.shard_format import data_spec, load_arrays, read_manifest_json

FORMAT = "stereopose-shards-v1"

SHARD_FIELDS: dict[str, tuple[tuple[str, ...], str]] = {
    "left_rgb": (("n", "S", "S", "3"), "uint8"),
    "right_rgb": (("n", "S", "S", "3"), "uint8"),
    "left_mask": (("n", "S", "S"), "bool"),
    "right_mask": (("n", "S", "S"), "bool"),
    "left_front": (("n", "S", "S", "3"), "uint16"),
    "left_back": (("n", "S", "S", "3"), "uint16"),
    "right_front": (("n", "S", "S", "3"), "uint16"),
    "right_back": (("n", "S", "S", "3"), "uint16"),
    "category": (("n",), "int64"),
    "instance": (("n",), "int64"),
    "scene": (("n",), "int64"),
    "slot": (("n",), "int64"),
    "R": (("n", "3", "3"), "float32"),
    "t": (("n", "3"), "float32"),
    "extents": (("n", "3"), "float32"),
    "nocs_scale": (("n",), "float32"),
    "handle_visible": (("n",), "bool"),
    "crop_left": (("n", "3"), "float32"),
    "crop_right": (("n", "3"), "float32"),
    "K": (("n", "3", "3"), "float32"),
    "baseline": (("n",), "float32"),
    "model_points": (("n", "1024", "3"), "float16"),
}
"""Array name -> (symbolic shape, dtype); 'n' = samples in the shard, 'S' = manifest crop_size."""

NOCS_DIVISOR = 65535.0
"""Stored NOCS maps are uint16 = round(NOCS * 65535)."""


@dataclass(frozen=True)
class ShardInfo:
    """One manifest entry."""

    path: Path
    samples: int
    scenes: tuple[int, int]


@dataclass(frozen=True)
class Manifest:
    """A parsed manifest.json; `raw` keeps every field for the training record."""

    root: Path
    crop_size: int
    split: str
    categories: tuple[str, ...]
    seed: int
    shards: tuple[ShardInfo, ...]
    raw: dict

    @property
    def samples(self) -> int:
        return sum(s.samples for s in self.shards)

    def spec(self) -> dict:
        """The data spec for train.json: the manifest without its shard list, plus totals."""
        return data_spec(self.raw, self.root, len(self.shards), self.samples)


def read_manifest(root: str | Path) -> Manifest:
    """Parse and check DIR/manifest.json; raise FileNotFoundError / ValueError naming the problem."""
    root = Path(root)
    path, raw = read_manifest_json(root, FORMAT, ("crop_size", "split", "categories"), "python -m perception.stereopose.datagen")
    shards = [ShardInfo(root / e["file"], int(e["samples"]), tuple(e.get("scenes", (0, 0)))) for e in raw["shards"]]
    if not shards:
        raise ValueError(f"{path}: lists no shards")
    return Manifest(root, int(raw["crop_size"]), str(raw["split"]), tuple(raw["categories"]),
                    int(raw.get("seed", 0)), tuple(shards), raw)


def load_shard(path: str | Path, crop_size: int, expected_samples: int | None = None) -> dict[str, np.ndarray]:
    """Decode one shard into arrays, checking every field of `SHARD_FIELDS` (shape and dtype)."""
    return load_arrays(path, SHARD_FIELDS, {"S": crop_size}, expected_samples)
