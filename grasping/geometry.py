"""Oriented boxes for collision filtering: the gripper's parts and the estimated objects.

Pure functions; a box is `Box(centre (3,), R (3, 3) box-to-world, half (3,) half sizes)`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasping.config import GripperConfig


@dataclass(frozen=True)
class Box:
    """An oriented box in the world."""

    centre: np.ndarray
    """(3,) centre (m)."""
    R: np.ndarray
    """(3, 3) rotation, box axes as columns."""
    half: np.ndarray
    """(3,) half sizes along the box axes (m)."""

    def corners(self) -> np.ndarray:
        """(8, 3) corner points."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        return self.centre + (signs * self.half) @ self.R.T

    def inflated(self, margin: float) -> "Box":
        """The box grown by `margin` on every side."""
        return Box(self.centre, self.R, self.half + margin)

    def lowest_z(self) -> float:
        """World z of the lowest corner."""
        return float(self.centre[2] - np.abs(self.R[2]) @ self.half)


def boxes_overlap(a: Box, b: Box) -> bool:
    """Separating-axis test of two oriented boxes (touching counts as overlap)."""
    axes = [a.R[:, i] for i in range(3)] + [b.R[:, i] for i in range(3)]
    axes += [np.cross(a.R[:, i], b.R[:, j]) for i in range(3) for j in range(3)]
    d = b.centre - a.centre
    for axis in axes:
        n = np.linalg.norm(axis)
        if n < 1e-9:
            continue  # parallel edges: covered by the face axes
        axis = axis / n
        ra = np.abs(a.R.T @ axis) @ a.half
        rb = np.abs(b.R.T @ axis) @ b.half
        if abs(d @ axis) > ra + rb:
            return False
    return True


def object_box(T_world_object: np.ndarray, extents) -> Box:
    """The tight box of an object at a canonical pose (centre = canonical origin)."""
    T = np.asarray(T_world_object, float)
    return Box(T[:3, 3].copy(), T[:3, :3].copy(), 0.5 * np.asarray(extents, float))


def gripper_boxes(T_world_tcp: np.ndarray, width: float, config: GripperConfig = GripperConfig(),
                  sweep: float = 0.0) -> dict[str, Box]:
    """Palm and finger boxes with the fingers open to `width`, each swept `sweep` back along -z
    (the volume passed through on an approach of that length ending at `T_world_tcp`)."""
    c = config
    parts = {
        "palm": ((0.0, 0.0, -(c.finger_back + 0.5 * c.palm_size[2])), c.palm_size),
        "finger_a": ((0.5 * width + 0.5 * c.finger_thickness, 0.0, c.tip_beyond_tcp - 0.5 * c.finger_length),
                     (c.finger_thickness, c.finger_width, c.finger_length)),
        "finger_b": ((-0.5 * width - 0.5 * c.finger_thickness, 0.0, c.tip_beyond_tcp - 0.5 * c.finger_length),
                     (c.finger_thickness, c.finger_width, c.finger_length)),
    }
    T = np.asarray(T_world_tcp, float)
    boxes = {}
    for name, (centre, size) in parts.items():
        centre = np.array(centre) - np.array([0.0, 0.0, 0.5 * sweep])
        half = 0.5 * (np.array(size) + np.array([0.0, 0.0, sweep]))
        boxes[name] = Box(T[:3, :3] @ centre + T[:3, 3], T[:3, :3].copy(), half)
    return boxes
