"""Convex obstacle shapes of estimated objects, and their overlap test against gripper boxes.

A symmetric object (bottle, cup) is a regular prism around its y axis circumscribing the cylinder
of the box's width and height: its estimated rotation about y is arbitrary, and a box turned by
45 degrees would stick out by 41 % of the radius. A mug is its oriented tight box.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from assets.categories import SYMMETRIC


@dataclass(frozen=True)
class Polytope:
    """A convex polytope in the world, described for separating-axis tests."""

    vertices: np.ndarray
    """(V, 3) vertices (m)."""
    normals: np.ndarray
    """(F, 3) unit face normal directions (one per parallel pair suffices)."""
    edges: np.ndarray
    """(E, 3) unit edge directions (one per parallel set)."""


def box_polytope(T_world_object: np.ndarray, extents) -> Polytope:
    """The tight box of `extents` (3,) centred on the canonical origin at a world pose."""
    T = np.asarray(T_world_object, float)
    half = 0.5 * np.asarray(extents, float)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    vertices = (signs * half) @ T[:3, :3].T + T[:3, 3]
    axes = T[:3, :3].T.copy()
    return Polytope(vertices, axes, axes)


def prism_polytope(T_world_object: np.ndarray, radius: float, height: float, sides: int = 12) -> Polytope:
    """Regular `sides`-gon prism about the canonical y axis, circumscribing a cylinder of `radius`."""
    if sides < 4 or sides % 2:
        raise ValueError(f"prism needs an even number of sides >= 4, got {sides}")
    T = np.asarray(T_world_object, float)
    corner = radius / np.cos(np.pi / sides)
    angles = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([corner * np.cos(angles), np.zeros(sides), corner * np.sin(angles)], 1)
    local = np.concatenate([ring + [0.0, -0.5 * height, 0.0], ring + [0.0, 0.5 * height, 0.0]])
    half_turn = angles[: sides // 2] + np.pi / sides
    side_normals = np.stack([np.cos(half_turn), np.zeros(sides // 2), np.sin(half_turn)], 1)
    rim_edges = np.stack([-np.sin(half_turn), np.zeros(sides // 2), np.cos(half_turn)], 1)
    axis = np.array([[0.0, 1.0, 0.0]])
    R = T[:3, :3]
    return Polytope(local @ R.T + T[:3, 3], np.concatenate([side_normals, axis]) @ R.T,
                    np.concatenate([rim_edges, axis]) @ R.T)


def object_polytope(category: str, T_world_object: np.ndarray, extents) -> Polytope:
    """Obstacle shape of an (estimated) object: a prism for symmetric categories, else its box."""
    extents = np.asarray(extents, float)
    if SYMMETRIC.get(category, False):
        return prism_polytope(T_world_object, 0.5 * max(extents[0], extents[2]), extents[1])
    return box_polytope(T_world_object, extents)


def separation(centres: np.ndarray, Rs: np.ndarray, halves: np.ndarray, poly: Polytope) -> np.ndarray:
    """(M,) separating-axis gap (m) between each of M boxes (centres (M, 3), Rs (M, 3, 3) axes as
    columns, halves (M, 3)) and `poly`: the largest gap between their projections over the box
    faces, the polytope faces and all box-edge x polytope-edge cross products. A gap <= 0 means
    overlap; a box clears `poly` grown by `margin` (every projection widened by it) iff gap > margin.
    Pairs whose bounding spheres are apart by more than `BROAD_PHASE` get +inf without the full test.
    """
    centres, Rs, halves = np.asarray(centres, float), np.asarray(Rs, float), np.asarray(halves, float)
    gap = np.full(len(centres), np.inf)
    middle = poly.vertices.mean(axis=0)
    radius = np.linalg.norm(poly.vertices - middle, axis=1).max()
    near = np.flatnonzero(np.linalg.norm(centres - middle, axis=1) - np.linalg.norm(halves, axis=1) - radius
                          <= BROAD_PHASE)
    if near.size == 0:
        return gap
    c, R, h = centres[near], Rs[near], halves[near]
    m = len(near)
    face_a = np.swapaxes(R, 1, 2)                                              # (m, 3, 3)
    crosses = np.cross(face_a[:, :, None, :], poly.edges[None, None, :, :]).reshape(m, -1, 3)
    axes = np.concatenate([face_a, np.broadcast_to(poly.normals, (m, *poly.normals.shape)), crosses], axis=1)
    norms = np.linalg.norm(axes, axis=2)
    valid = norms > 1e-9
    axes = axes / np.where(valid, norms, 1.0)[..., None]
    reach = (np.abs(axes @ R) * h[:, None, :]).sum(axis=2)
    centre = (axes @ c[:, :, None])[..., 0]
    projected = axes @ poly.vertices.T
    gaps = np.maximum(centre - reach - projected.max(axis=2), projected.min(axis=2) - centre - reach)
    gap[near] = np.where(valid, gaps, -np.inf).max(axis=1)
    return gap


BROAD_PHASE = 0.1
"""Bounding-sphere distance (m) beyond which `separation` skips the exact test (larger than any
margin used with it)."""


def boxes_hit_polytope(centres: np.ndarray, Rs: np.ndarray, halves: np.ndarray, poly: Polytope,
                       margin: float = 0.0) -> np.ndarray:
    """(M,) whether each box overlaps `poly` grown by `margin` (see `separation`)."""
    if margin > BROAD_PHASE:
        raise ValueError(f"margin {margin} exceeds the broad phase distance {BROAD_PHASE}")
    return separation(centres, Rs, halves, poly) <= margin
