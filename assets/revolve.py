"""Solids of revolution about the y axis from a closed (r, y) profile.

A profile is an (n, 2) array of (radius, height) points that starts and ends on the axis
(r = 0) and does not cross itself; revolving it gives a closed, watertight triangle mesh.
"""
from __future__ import annotations

import numpy as np


def revolve_profile(profile: np.ndarray, segments: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Revolve a closed profile about +y.

    Args:
        profile: (n, 2) points (r, y), n >= 3, r[0] == r[-1] == 0, r[1:-1] > 0.
        segments: number of angular steps (>= 3).

    Returns:
        vertices (2 + (n-2)*segments, 3) float64 and faces (F, 3) int64, outward-oriented
        (positive signed volume). Vertex 0 and 1 are the two poles.
    """
    profile = np.asarray(profile, dtype=np.float64)
    if profile.ndim != 2 or profile.shape[1] != 2 or len(profile) < 3:
        raise ValueError(f"profile must be (n>=3, 2), got {profile.shape}")
    if segments < 3:
        raise ValueError(f"segments must be >= 3, got {segments}")
    if abs(profile[0, 0]) > 1e-12 or abs(profile[-1, 0]) > 1e-12:
        raise ValueError("profile must start and end on the axis (r = 0)")
    inner = profile[1:-1]
    if np.any(inner[:, 0] <= 0):
        raise ValueError("interior profile points must have r > 0")

    theta = np.arange(segments) * (2.0 * np.pi / segments)
    cos, sin = np.cos(theta), np.sin(theta)
    rings = len(inner)
    ring_xyz = np.empty((rings, segments, 3))
    ring_xyz[:, :, 0] = inner[:, :1] * cos[None, :]
    ring_xyz[:, :, 1] = inner[:, 1:2]
    ring_xyz[:, :, 2] = -inner[:, :1] * sin[None, :]
    poles = np.array([[0.0, profile[0, 1], 0.0], [0.0, profile[-1, 1], 0.0]])
    vertices = np.concatenate([poles, ring_xyz.reshape(-1, 3)])

    def ring_index(i: int, j: np.ndarray) -> np.ndarray:
        return 2 + i * segments + (j % segments)

    j = np.arange(segments)
    faces = [np.stack([np.zeros(segments, np.int64), ring_index(0, j), ring_index(0, j + 1)], 1)]
    for i in range(rings - 1):
        a, b = ring_index(i, j), ring_index(i, j + 1)
        c, d = ring_index(i + 1, j + 1), ring_index(i + 1, j)
        faces.append(np.stack([a, d, c], 1))
        faces.append(np.stack([a, c, b], 1))
    last = rings - 1
    faces.append(np.stack([np.ones(segments, np.int64), ring_index(last, j + 1), ring_index(last, j)], 1))
    faces = np.concatenate(faces).astype(np.int64)
    if signed_volume(vertices, faces) < 0:
        faces = faces[:, ::-1].copy()
    return vertices, faces


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh (positive when faces point outward)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
