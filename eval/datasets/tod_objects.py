"""KeyPose's object files (`objects/<name>.obj`): the mesh's vertices and the labelled keypoints.

Each file holds named parts: `o mesh` (the object's vertices) and `o kp.000`, `o kp.001`, ...
(one small cube of vertices per keypoint; the keypoint is the cube's mean). Only `v` lines are
read. Keypoint 0 is the top centre of the object's axis, keypoint 1 the bottom centre, and a
mug's keypoint 2 sits on its handle.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


class ObjectFileError(ValueError):
    """A missing or malformed object file; names the file."""


@dataclass(frozen=True)
class TodObject:
    """One object file: `vertices` (V, 3) and `keypoints` (K, 3), metres, in the mesh frame."""

    name: str
    vertices: np.ndarray
    keypoints: np.ndarray


def read_object(path: str | Path) -> TodObject:
    """The mesh vertices and keypoints of one KeyPose object file."""
    path = Path(path)
    if not path.is_file():
        raise ObjectFileError(f"{path}: missing")
    parts: dict[str, list[list[float]]] = {}
    current = None
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        fields = line.split()
        if not fields:
            continue
        if fields[0] == "o":
            current = " ".join(fields[1:])
            parts.setdefault(current, [])
        elif fields[0] == "v":
            if current is None:
                raise ObjectFileError(f"{path} line {number}: a vertex before any 'o' part")
            try:
                parts[current].append([float(x) for x in fields[1:4]])
            except ValueError:
                raise ObjectFileError(f"{path} line {number}: not a vertex: {line.strip()!r}") from None
            if len(parts[current][-1]) != 3:
                raise ObjectFileError(f"{path} line {number}: a vertex needs 3 coordinates")
    meshes = [v for name, v in parts.items() if "mesh" in name and v]
    if not meshes:
        raise ObjectFileError(f"{path}: no 'o mesh' part with vertices")
    keypoints = {}
    for name, vertices in parts.items():
        if name.startswith("kp.") and vertices:
            try:
                keypoints[int(name[3:])] = np.mean(np.asarray(vertices), axis=0)
            except ValueError:
                raise ObjectFileError(f"{path}: keypoint part {name!r} is not kp.NNN") from None
    if sorted(keypoints) != list(range(len(keypoints))) or len(keypoints) < 2:
        raise ObjectFileError(f"{path}: keypoints {sorted(keypoints)}; expected kp.000, kp.001[, ...]")
    return TodObject(path.stem, np.asarray(meshes[0], np.float64),
                     np.stack([keypoints[i] for i in range(len(keypoints))]))
