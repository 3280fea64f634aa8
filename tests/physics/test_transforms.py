"""Batched rotation conversions give the per-matrix values exactly (grasp trials stay bit-identical)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physics.transforms import (pos_quat_from_pose, pose_from_pos_quat, quats_from_rotations, rotation_about,
                                rotations_about)


def test_batched_quaternions_equal_one_matrix_at_a_time_with_w_non_negative():
    R = Rotation.random(200, random_state=3).as_matrix()
    quats = quats_from_rotations(R)
    assert quats.shape == (200, 4) and np.all(quats[:, 3] >= 0)
    for r, q in zip(R, quats):
        single = Rotation.from_matrix(r).as_quat()
        assert np.array_equal(q, single if single[3] >= 0 else -single)
        assert np.allclose(Rotation.from_quat(q).as_matrix(), r)


def test_pose_round_trip_and_shape_errors():
    T = pose_from_pos_quat([0.1, -0.2, 0.3], Rotation.from_rotvec([0.0, 2.5, 0.0]).as_quat())
    pos, quat = pos_quat_from_pose(T)
    assert np.allclose(pose_from_pos_quat(pos, quat), T) and quat[3] >= 0
    with pytest.raises(ValueError, match="rotations must be"):
        quats_from_rotations(np.eye(3))
    with pytest.raises(ValueError, match="angles must be"):
        rotations_about([1, 0, 0], np.zeros((2, 2)))


def test_batched_rotations_about_an_axis_equal_one_angle_at_a_time():
    axis, angles = np.array([0.3, -1.0, 2.0]), np.linspace(-0.4, 0.4, 97)
    batch = rotations_about(axis, angles)
    assert batch.shape == (97, 3, 3)
    for R, angle in zip(batch, angles):
        assert np.array_equal(R, rotation_about(axis, angle))
    assert np.allclose(batch[-1] @ axis, axis)
