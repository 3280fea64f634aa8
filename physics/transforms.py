"""Rigid transforms as 4x4 matrices and (position, quaternion x y z w) pairs, PyBullet's order."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def pose_from_pos_quat(pos, quat) -> np.ndarray:
    """(4, 4) from a position (3,) and a unit quaternion (4,) in x y z w order."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(quat, float)).as_matrix()
    T[:3, 3] = np.asarray(pos, float)
    return T


def pos_quat_from_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion (4,) x y z w with w >= 0) of a (4, 4) rigid transform."""
    T = np.asarray(T, float)
    quat = Rotation.from_matrix(T[:3, :3]).as_quat()
    if quat[3] < 0:
        quat = -quat
    return T[:3, 3].copy(), quat


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a (4, 4) rigid transform."""
    T = np.asarray(T, float)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def rotation_about(axis, angle: float) -> np.ndarray:
    """(3, 3) rotation by `angle` (rad) about `axis` (any non-zero length)."""
    axis = np.asarray(axis, float)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()


def rot_y(theta) -> np.ndarray:
    """Rotation(s) about the y axis by `theta` radians: (3, 3) or (..., 3, 3)."""
    theta = np.asarray(theta, float)
    c, s = np.cos(theta), np.sin(theta)
    R = np.zeros(theta.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 1, 1], R[..., 2, 0], R[..., 2, 2] = c, s, 1.0, -s, c
    return R


def make_pose(R: np.ndarray, t) -> np.ndarray:
    """(4, 4) from a rotation (3, 3) and a translation (3,)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.asarray(t, float)
    return T
