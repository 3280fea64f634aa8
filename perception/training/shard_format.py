"""The read side shared by every shard format: manifest checks, array shapes, train.json specs.

A format declares its arrays as `FIELDS = {name: (symbolic shape, dtype)}`, where a shape is a
tuple of sizes by name ('n' = records in the shard, format-specific names such as 'S') or as
digits ('3'); `concrete_shape` resolves it against the sizes of one shard.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

Fields = dict[str, tuple[tuple[str, ...], str]]
MANIFEST_FILE = "manifest.json"


def concrete_shape(shape: tuple[str, ...], sizes: dict[str, int]) -> tuple[int, ...]:
    """A symbolic shape with each name replaced by `sizes[name]` and each digit string by its value."""
    return tuple(sizes[d] if d in sizes else int(d) for d in shape)


def empty_arrays(fields: Fields, sizes: dict[str, int]) -> dict[str, np.ndarray]:
    """Zero-record arrays of every field (a shard whose items gave no record)."""
    return {k: np.zeros(concrete_shape(shape, {**sizes, "n": 0}), dtype) for k, (shape, dtype) in fields.items()}


def read_manifest_json(root: Path, fmt: str, required: tuple[str, ...], how_to_make: str) -> tuple[Path, dict]:
    """(path, parsed manifest.json of `root`) after checking its format and `required` keys.

    FileNotFoundError naming `how_to_make` when it is missing; ValueError for a wrong format or
    a missing key; FileNotFoundError when a listed shard file is missing.
    """
    path = Path(root) / MANIFEST_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {fmt} manifest at {path} (make it with `{how_to_make}`)")
    raw = json.loads(path.read_text())
    if raw.get("format") != fmt:
        raise ValueError(f"{path}: format is {raw.get('format')!r}, expected {fmt!r}")
    for key in (*required, "shards"):
        if key not in raw:
            raise ValueError(f"{path}: missing field {key!r}")
    for entry in raw["shards"]:
        if not (Path(root) / entry["file"]).is_file():
            raise FileNotFoundError(f"{path} lists {entry['file']} but {Path(root) / entry['file']} does not exist")
    return path, raw


def load_arrays(path: str | Path, fields: Fields, sizes: dict[str, int], expected: int | None,
                unit: str = "samples") -> dict[str, np.ndarray]:
    """Decode one shard, checking every field's presence, shape and dtype; the record count n is
    that of the first field, and must equal `expected` (the manifest's) when given."""
    path = Path(path)
    with np.load(path) as data:
        missing = [k for k in fields if k not in data.files]
        if missing:
            raise ValueError(f"{path}: missing arrays {missing}")
        arrays = {k: data[k] for k in fields}
    n = len(next(iter(arrays.values())))
    if expected is not None and n != expected:
        raise ValueError(f"{path}: holds {n} {unit} but the manifest says {expected}")
    for key, (shape, dtype) in fields.items():
        want = concrete_shape(shape, {**sizes, "n": n})
        got = arrays[key]
        if got.shape != want or got.dtype != np.dtype(dtype):
            raise ValueError(f"{path}: {key} must be {want} {dtype}, got {got.shape} {got.dtype}")
    return arrays


def data_spec(raw: dict, root: Path, n_shards: int, samples: int) -> dict:
    """The data spec for train.json: the manifest without its shard list, plus totals."""
    spec = {k: v for k, v in raw.items() if k != "shards"}
    spec.update(path=str(root), n_shards=n_shards, samples=samples)
    return spec


@dataclass(frozen=True)
class FrameManifest:
    """A parsed manifest.json of a full-frame format (depth frames, segmentation views): frames of
    width x height with up to `max_objects` slots, from one split."""

    root: Path
    width: int
    height: int
    max_objects: int
    split: str
    shards: tuple[tuple[Path, int], ...]
    raw: dict

    @property
    def samples(self) -> int:
        """Records over all shards (frames, or scenes of two views)."""
        return sum(n for _, n in self.shards)

    def spec(self) -> dict:
        """The data spec for train.json: the manifest without its shard list, plus totals."""
        return data_spec(self.raw, self.root, len(self.shards), self.samples)


def read_frame_manifest(root: str | Path, fmt: str, how_to_make: str) -> FrameManifest:
    """Parse DIR/manifest.json of a full-frame format `fmt`; FileNotFoundError / ValueError naming
    the problem (see `read_manifest_json`), also for a manifest that lists no non-empty shard."""
    root = Path(root)
    path, raw = read_manifest_json(root, fmt, ("width", "height", "max_objects", "split"), how_to_make)
    shards = [(root / e["file"], int(e["samples"])) for e in raw["shards"] if int(e["samples"]) > 0]
    if not shards:
        raise ValueError(f"{path}: lists no non-empty shard")
    return FrameManifest(root, int(raw["width"]), int(raw["height"]), int(raw["max_objects"]), str(raw["split"]),
                         tuple(shards), raw)
