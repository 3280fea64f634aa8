"""The `depth-completion-shards-v1` format: full frames for depth completion (TransCG-style).

A directory holds `manifest.json` and `shard-XXXXX.npz` files (np.savez_compressed), each with n
frames at the stored resolution H x W (`DEPTH_FIELDS`). Depths are metres, 0 = no value:
`raw_depth` is the active-stereo sensor's reading, `gt_depth` the exact z of the first surface
(glass included). `category[k, i - 1]` is the category id of slot i of frame k (−1 = empty), so
`instance_mask == i` selects one object. `K` is the intrinsics at the stored resolution.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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
        spec = {k: v for k, v in self.raw.items() if k != "shards"}
        spec.update(path=str(self.root), n_shards=len(self.shards), samples=self.samples)
        return spec


def read_depth_manifest(root: str | Path) -> DepthManifest:
    """Parse DIR/manifest.json; FileNotFoundError / ValueError naming the problem."""
    root = Path(root)
    path = root / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"no depth-completion manifest at {path} "
                                "(make frames with `python -m perception.baselines.depth_data`)")
    raw = json.loads(path.read_text())
    if raw.get("format") != FORMAT:
        raise ValueError(f"{path}: format is {raw.get('format')!r}, expected {FORMAT!r}")
    for key in ("width", "height", "max_objects", "split", "shards"):
        if key not in raw:
            raise ValueError(f"{path}: missing field {key!r}")
    shards = []
    for entry in raw["shards"]:
        file = root / entry["file"]
        if not file.is_file():
            raise FileNotFoundError(f"{path} lists {entry['file']} but {file} does not exist")
        if int(entry["samples"]) > 0:
            shards.append((file, int(entry["samples"])))
    if not shards:
        raise ValueError(f"{path}: lists no non-empty shard")
    return DepthManifest(root, int(raw["width"]), int(raw["height"]), int(raw["max_objects"]), str(raw["split"]),
                         tuple(shards), raw)


def load_depth_shard(path: str | Path, expected: int | None, height: int, width: int,
                     max_objects: int) -> dict[str, np.ndarray]:
    """Decode one shard, checking every field's shape and dtype."""
    path = Path(path)
    with np.load(path) as data:
        missing = [k for k in DEPTH_FIELDS if k not in data.files]
        if missing:
            raise ValueError(f"{path}: missing arrays {missing}")
        arrays = {k: data[k] for k in DEPTH_FIELDS}
    n = len(arrays["scene"])
    if expected is not None and n != expected:
        raise ValueError(f"{path}: holds {n} frames but the manifest says {expected}")
    sizes = {"n": n, "H": height, "W": width, "K_max": max_objects}
    for key, (shape, dtype) in DEPTH_FIELDS.items():
        want = tuple(sizes[d] if d in sizes else int(d) for d in shape)
        if arrays[key].shape != want or arrays[key].dtype != np.dtype(dtype):
            raise ValueError(f"{path}: {key} must be {want} {dtype}, got {arrays[key].shape} {arrays[key].dtype}")
    return arrays


def write_depth_shard(path: Path, frames: list[dict[str, np.ndarray]], height: int, width: int,
                      max_objects: int) -> int:
    """Stack frames and write them atomically; returns the frame count."""
    if frames:
        arrays = {k: np.stack([f[k] for f in frames]).astype(DEPTH_FIELDS[k][1]) for k in DEPTH_FIELDS}
    else:
        sizes = {"n": 0, "H": height, "W": width, "K_max": max_objects}
        arrays = {k: np.zeros([sizes[d] if d in sizes else int(d) for d in shape], dtype)
                  for k, (shape, dtype) in DEPTH_FIELDS.items()}
    write_npz(path, arrays)
    return len(frames)
