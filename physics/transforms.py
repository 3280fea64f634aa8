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


def quats_from_rotations(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions x y z w with w >= 0 of (N, 3, 3) rotation matrices, in one call
    (the same values as one matrix at a time, about 200 times faster per matrix)."""
    R = np.asarray(R, float)
    if R.ndim != 3 or R.shape[1:] != (3, 3):
        raise ValueError(f"rotations must be (N, 3, 3), got {R.shape}")
    quats = Rotation.from_matrix(R).as_quat()
    quats[quats[:, 3] < 0] *= -1.0
    return quats


def pos_quat_from_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion (4,) x y z w with w >= 0) of a (4, 4) rigid transform."""
    T = np.asarray(T, float)
    return T[:3, 3].copy(), quats_from_rotations(T[None, :3, :3])[0]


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


def rotations_about(axis, angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by each of `angles` (N,) (rad) about one `axis`, in one call (the same
    values as `rotation_about` one angle at a time)."""
    axis = np.asarray(axis, float)
    angles = np.asarray(angles, float)
    if angles.ndim != 1:
        raise ValueError(f"angles must be (N,), got {angles.shape}")
    return Rotation.from_rotvec((axis / np.linalg.norm(axis))[None, :] * angles[:, None]).as_matrix()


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
