"""Convex decomposition (PyBullet's V-HACD) of glass assets, cached on disk.

A dynamic PyBullet body collides as the convex hull of its mesh, which would turn a cup into a
solid cylinder; V-HACD splits it into convex parts that keep the cavity. Results are cached under
`cache_dir("vhacd")`, keyed by the asset's name, its exact geometry and the decomposition
parameters, so a second call is a file lookup. Instances whose hulls ship with the package
(`assets.shipped_hulls`: the test split's) are written to the cache from there instead of being
decomposed, when their geometry and the parameters match.
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assets.cache import cache_dir
from assets.shipped_hulls import shipped_obj


@dataclass(frozen=True)
class VhacdParams:
    """V-HACD settings (see pybullet.vhacd)."""

    resolution: int = 200_000
    """Maximum voxels in the voxelisation stage."""
    depth: int = 20
    concavity: float = 0.0015
    max_vertices_per_hull: int = 64
    min_volume_per_hull: float = 0.0001


COLLISION_FACE_BUDGET = 50_000
"""Meshes with more faces are decimated (quadric edge collapse) to this many before V-HACD; the
rendered mesh keeps every face. Our procedural glassware has 2-20k faces."""


@dataclass(frozen=True)
class CollisionMesh:
    """A cached decomposition: the OBJ file PyBullet loads, and whether it came from the cache
    (or the shipped hulls: `shipped`) rather than from a decomposition run now."""

    path: Path
    cache_hit: bool
    shipped: bool = False


def cache_key(asset, params: VhacdParams) -> str:
    """Hex key from the asset's name, geometry hash and the decomposition parameters."""
    spec = json.dumps({"name": asset.name, "mesh": asset.mesh_hash, "vhacd": dataclasses.asdict(params),
                       "face_budget": COLLISION_FACE_BUDGET}, sort_keys=True)
    return hashlib.sha256(spec.encode()).hexdigest()[:24]


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level stdout (V-HACD prints its progress there)."""
    fd = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)


def collision_mesh(asset, params: VhacdParams = VhacdParams()) -> CollisionMesh:
    """Decompose `asset` into convex hulls (cached; from the shipped hulls where they match) and
    return the OBJ path."""
    import pybullet

    directory = cache_dir("vhacd")
    target = directory / f"{asset.name}-{cache_key(asset, params)}.obj"
    if target.exists():
        return CollisionMesh(target, True)
    shipped = shipped_obj(asset.name, asset.vertices, asset.faces, dataclasses.asdict(params), COLLISION_FACE_BUDGET)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        if shipped is not None:
            (Path(tmp) / "out.obj").write_text(shipped)
            os.replace(Path(tmp) / "out.obj", target)  # atomic, as below
            return CollisionMesh(target, True, shipped=True)
        source = Path(tmp) / "in.obj"
        write_obj(source, *decimated(asset.vertices, asset.faces, COLLISION_FACE_BUDGET))
        out = Path(tmp) / "out.obj"
        with _quiet_stdout():
            pybullet.vhacd(str(source), str(out), str(Path(tmp) / "log.txt"),
                           resolution=params.resolution, depth=params.depth, concavity=params.concavity,
                           maxNumVerticesPerCH=params.max_vertices_per_hull,
                           minVolumePerCH=params.min_volume_per_hull)
        if not out.exists() or not read_obj_parts(out):
            raise RuntimeError(f"V-HACD produced no hulls for {asset.name}")
        os.replace(out, target)  # atomic: parallel workers never see a partial file
    return CollisionMesh(target, False)


def decimated(vertices: np.ndarray, faces: np.ndarray, budget: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V', 3), faces (F', 3)) with F' <= `budget`: the mesh itself when it fits, else a
    quadric-decimated copy (fast_simplification)."""
    if len(faces) <= budget:
        return vertices, faces
    import fast_simplification

    out_vertices, out_faces = fast_simplification.simplify(np.asarray(vertices, np.float64), np.asarray(faces, np.int32),
                                                           target_count=budget)
    return np.asarray(out_vertices, np.float64), np.asarray(out_faces, np.int64)


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write a triangle mesh as Wavefront OBJ (1-based indices)."""
    with open(path, "w") as f:
        np.savetxt(f, vertices, fmt="v %.9g %.9g %.9g")
        np.savetxt(f, faces + 1, fmt="f %d %d %d")


def read_obj_parts(path: Path) -> list[np.ndarray]:
    """Vertex arrays (n_i, 3) of each `o` object in an OBJ file (V-HACD output)."""
    parts: list[list[list[float]]] = []
    for line in Path(path).read_text().splitlines():
        if line.startswith("o "):
            parts.append([])
        elif line.startswith("v "):
            if not parts:
                parts.append([])
            parts[-1].append([float(x) for x in line.split()[1:4]])
    return [np.asarray(p) for p in parts if p]
