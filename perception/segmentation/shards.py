"""The `segmentation-shards-v1` format: stereo views of whole scenes with their instance masks.

A directory holds `manifest.json` and `shard-XXXXX.npz` files (np.savez_compressed), each with n
scenes at H x W (`SEGMENTATION_FIELDS`). `left_mask` / `right_mask` are the env's
`instance_mask` / `instance_mask_right` (0 = none, i = slot i in both views);
`category[k, i - 1]` is the category id of slot i of scene k (−1 = empty); `K` the intrinsics
of both views and `baseline` the stereo baseline (m).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.training.shard_format import data_spec, empty_arrays, load_arrays, read_manifest_json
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


@dataclass(frozen=True)
class SegmentationManifest:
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
        """Scenes (each gives two views)."""
        return sum(n for _, n in self.shards)

    def spec(self) -> dict:
        """The data spec for train.json: the manifest without its shard list, plus totals."""
        return data_spec(self.raw, self.root, len(self.shards), self.samples)


def read_segmentation_manifest(root: str | Path) -> SegmentationManifest:
    """Parse DIR/manifest.json; FileNotFoundError / ValueError naming the problem."""
    root = Path(root)
    path, raw = read_manifest_json(root, FORMAT, ("width", "height", "max_objects", "split"),
                                   "python -m perception.segmentation.datagen")
    shards = [(root / e["file"], int(e["samples"])) for e in raw["shards"] if int(e["samples"]) > 0]
    if not shards:
        raise ValueError(f"{path}: lists no non-empty shard")
    return SegmentationManifest(root, int(raw["width"]), int(raw["height"]), int(raw["max_objects"]),
                                str(raw["split"]), tuple(shards), raw)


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
