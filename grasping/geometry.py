"""The gripper's parts as oriented boxes, for collision filtering (pure functions).

A box is `Box(centre (3,), R (3, 3) box-to-world, half (3,) half sizes)`; the batched form is three
arrays with a leading candidate axis.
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


PARTS = ("palm", "finger_a", "finger_b")
"""Gripper parts, in the order of the batched arrays."""


def gripper_boxes_many(T_world_tcp: np.ndarray, widths: np.ndarray, config: GripperConfig = GripperConfig(),
                       sweep: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes of N gripper poses (N, 4, 4) open to `widths` (N,), each part swept `sweep` back along
    -z (the volume passed through on an approach of that length ending at the pose).

    Returns centres (N, 3, 3), rotations (N, 3, 3) (shared by the parts) and halves (N, 3, 3), the
    second axis running over `PARTS`.
    """
    c = config
    T = np.asarray(T_world_tcp, float)
    w = np.asarray(widths, float)
    n = len(T)
    local = np.zeros((n, 3, 3))
    local[:, 0, 2] = -(c.finger_back + 0.5 * c.palm_size[2])
    finger_x = 0.5 * w + 0.5 * c.finger_thickness
    local[:, 1, 0], local[:, 2, 0] = finger_x, -finger_x
    local[:, 1:, 2] = c.tip_beyond_tcp - 0.5 * c.finger_length
    local[:, :, 2] -= 0.5 * sweep
    halves = np.empty((n, 3, 3))
    halves[:, 0] = 0.5 * np.array(c.palm_size)
    halves[:, 1:] = 0.5 * np.array([c.finger_thickness, c.finger_width, c.finger_length])
    halves[:, :, 2] += 0.5 * sweep
    centres = np.einsum("nij,npj->npi", T[:, :3, :3], local) + T[:, None, :3, 3]
    return centres, T[:, :3, :3], halves


def gripper_boxes(T_world_tcp: np.ndarray, width: float, config: GripperConfig = GripperConfig(),
                  sweep: float = 0.0) -> dict[str, Box]:
    """Palm and finger boxes of one gripper pose open to `width` (see `gripper_boxes_many`)."""
    centres, Rs, halves = gripper_boxes_many(np.asarray(T_world_tcp, float)[None], np.array([width]), config, sweep)
    return {name: Box(centres[0, k], Rs[0].copy(), halves[0, k]) for k, name in enumerate(PARTS)}
