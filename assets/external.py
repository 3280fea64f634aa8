"""Users' own meshes (obj, ply, stl, glb) as glass assets of a given category."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import trimesh

from assets.categories import check_category
from assets.generators import Shape
from assets.instance import GlassAsset, canonicalize

SUPPORTED_SUFFIXES = (".obj", ".ply", ".stl", ".glb")
MIN_EXTENT, MAX_EXTENT = 0.01, 0.5
"""Accepted range of the largest box side after scaling (m): tabletop glassware."""


class MeshFileError(ValueError):
    """A mesh file that cannot become an asset; the message names the file and the problem."""


def load_mesh_asset(path: str | Path, category: str, *, rotation: np.ndarray | None = None,
                    scale: float = 1.0, require_watertight: bool = True, name: str | None = None,
                    handle_min_radius: float | None = None) -> GlassAsset:
    """Load a mesh file as a canonical-frame asset.

    The file's own axes are taken as the canonical axes (y up, a mug's handle toward +x) after
    applying `rotation` (3x3, file frame -> canonical frame) and `scale` (e.g. 0.001 for mm).
    The result is translated so its tight bounding box is centred at the origin.

    Args:
        handle_min_radius: for mugs, faces on the +x side whose centroid lies farther than this
            from the body axis are labelled handle (default 1.02 x half the z extent).

    Raises:
        ValueError: unknown category.
        MeshFileError: missing or unreadable file, unsupported format, no triangles, not
            watertight (when required), non-finite coordinates, or a degenerate / implausible size.
    """
    check_category(category)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"scale must be a positive finite number (e.g. 0.001 for a file in mm), got {scale!r}; "
                         "mirror a mesh with `rotation`, not a negative scale")
    path = Path(path)
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise MeshFileError(f"{path}: unsupported mesh format {path.suffix!r}; use one of {SUPPORTED_SUFFIXES}")
    if not path.is_file():
        raise MeshFileError(f"{path}: no such file")
    try:
        data = path.read_bytes()
        text = _utf8_text(data, path.suffix.lower())
        source = {"file_obj": path} if text is data else {"file_obj": io.BytesIO(text), "file_type": path.suffix.lower()[1:]}
        loaded = trimesh.load(**source, force="mesh", process=False)  # raw: processing would drop NaN vertices
    except Exception as err:  # trimesh raises many types for corrupt files
        raise MeshFileError(f"{path}: unreadable mesh file ({type(err).__name__}: {err})") from err
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshFileError(f"{path}: the file holds no triangles")
    bad = ~np.isfinite(np.asarray(loaded.vertices, np.float64)).all(axis=1)
    if bad.any():
        raise MeshFileError(f"{path}: {int(bad.sum())} vertices have non-finite (NaN or infinite) coordinates, "
                            f"e.g. vertex {int(np.flatnonzero(bad)[0])}")
    loaded.process()  # merge duplicate vertices (as a loader with process=True would)
    vertices = np.asarray(loaded.vertices, np.float64) * float(scale)
    if rotation is not None:
        rotation = np.asarray(rotation, np.float64)
        if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) \
                or np.linalg.det(rotation) < 0:
            raise ValueError("rotation must be a proper 3x3 rotation matrix")
        vertices = vertices @ rotation.T
    faces = np.asarray(loaded.faces, np.int64)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if require_watertight and not mesh.is_watertight:
        raise MeshFileError(f"{path}: mesh is not watertight (open boundary or non-manifold edges); "
                            "pass require_watertight=False to accept it anyway")
    extents = mesh.extents
    if extents.min() < 1e-3 or not MIN_EXTENT <= extents.max() <= MAX_EXTENT:
        raise MeshFileError(f"{path}: degenerate or implausible size {np.round(extents, 4).tolist()} m after "
                            f"scale {scale}; expected the largest side in [{MIN_EXTENT}, {MAX_EXTENT}] m and "
                            "every side >= 1 mm (wrong units? set scale=)")
    if require_watertight and mesh.volume <= 0:
        raise MeshFileError(f"{path}: mesh encloses no positive volume (inverted faces?)")
    shape = canonicalize(Shape(vertices, faces, np.zeros(len(faces), np.uint8)))
    labels = _handle_labels(shape, handle_min_radius) if category == "mug" else shape.part_labels
    return GlassAsset(category, "external", 0, name or path.stem, shape.vertices, shape.faces, labels,
                      {"source": str(path), "scale": float(scale),
                       "rotation": None if rotation is None else rotation.tolist()})


def _utf8_text(data: bytes, suffix: str) -> bytes:
    """`data` with its text parts as UTF-8: an OBJ, an ASCII STL or a PLY header that is not valid
    UTF-8 is read as Latin-1 (every byte is a character; the numbers are ASCII either way), so a
    comment or name in another 8-bit encoding does not make the file unreadable. Binary parts
    (GLB, binary STL, a binary PLY body) and valid UTF-8 come back as the same object."""
    try:
        data.decode("utf-8")
        return data
    except UnicodeDecodeError:
        pass
    binary_stl = len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little")
    if suffix == ".obj" or (suffix == ".stl" and not binary_stl):
        return data.decode("latin-1").encode("utf-8")
    if suffix == ".ply":
        end = data.find(b"end_header")
        if end >= 0:
            end += len(b"end_header")
            return data[:end].decode("latin-1").encode("utf-8") + data[end:]
    return data


def _handle_labels(shape: Shape, min_radius: float | None) -> np.ndarray:
    """Label mug faces outside the body cylinder on the +x side as handle.

    The body cylinder's radius is half the z extent (the handle lies in the z = 0 plane and is
    narrower than the body) and its axis touches the body's -x side.
    """
    lo, hi = shape.vertices.min(0), shape.vertices.max(0)
    radius = 0.5 * (hi[2] - lo[2])
    axis_x, axis_z = lo[0] + radius, 0.5 * (lo[2] + hi[2])
    centroid = shape.vertices[shape.faces].mean(axis=1)
    radial = np.hypot(centroid[:, 0] - axis_x, centroid[:, 2] - axis_z)
    threshold = min_radius if min_radius is not None else 1.02 * radius
    return ((centroid[:, 0] > axis_x) & (radial > threshold)).astype(np.uint8)
