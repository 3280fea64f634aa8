"""Closed tubes swept along planar paths (mug handles)."""
from __future__ import annotations

import numpy as np

from assets.revolve import signed_volume


def sweep_tube(path: np.ndarray, half_thickness: float, half_width: float,
               sides: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Sweep an elliptical cross-section along a path in the z = 0 plane, with flat end caps.

    Args:
        path: (k, 3) points with z = 0, k >= 2, consecutive points distinct.
        half_thickness: semi-axis of the section in the path plane (m).
        half_width: semi-axis of the section along z (m).
        sides: points per cross-section ring.

    Returns:
        vertices (k*sides + 2, 3), faces (F, 3): a closed, outward-oriented tube.
    """
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise ValueError(f"path must be (k>=2, 3), got {path.shape}")
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    binormal = np.array([0.0, 0.0, 1.0])
    normal = np.cross(binormal, tangent)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    psi = np.arange(sides) * (2 * np.pi / sides)
    rings = (path[:, None, :]
             + half_thickness * np.cos(psi)[None, :, None] * normal[:, None, :]
             + half_width * np.sin(psi)[None, :, None] * binormal[None, None, :])
    k = len(path)
    vertices = np.concatenate([rings.reshape(-1, 3), path[[0, -1]]])
    start_c, end_c = k * sides, k * sides + 1
    j = np.arange(sides)
    idx = lambda i, jj: i * sides + (jj % sides)  # noqa: E731
    faces = []
    for i in range(k - 1):
        a, b, c, d = idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)
        faces += [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    faces.append(np.stack([np.full(sides, start_c), idx(0, j + 1), idx(0, j)], 1))
    faces.append(np.stack([np.full(sides, end_c), idx(k - 1, j), idx(k - 1, j + 1)], 1))
    faces = np.concatenate(faces).astype(np.int64)
    if signed_volume(vertices, faces) < 0:
        faces = faces[:, ::-1].copy()
    return vertices, faces
