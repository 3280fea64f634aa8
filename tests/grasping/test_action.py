"""Action validation: every bad input raises a ValueError that names the problem."""
import numpy as np
import pytest

from physics.transforms import make_pose, rotation_about
from grasping.action import make_action, parse_action

GOOD = np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0, 0.04])


@pytest.mark.parametrize("action, message", [
    (GOOD[:7], r"shape \(8,\)"),
    (np.stack([GOOD, GOOD]), r"shape \(8,\)"),
    (np.concatenate([GOOD, [0.0]]), r"shape \(8,\)"),
    ("grasp", "numeric"),
    (np.where(np.arange(8) == 1, np.nan, GOOD), "NaN or infinite entries: y"),
    (np.where(np.arange(8) == 7, np.inf, GOOD), "NaN or infinite entries: width"),
    (np.where(np.arange(8) == 5, -np.inf, GOOD), "NaN or infinite entries: qz"),
    (np.where((np.arange(8) >= 3) & (np.arange(8) < 7), 0.0, GOOD), "quaternion is zero"),
    (np.where(np.arange(8) == 7, -0.001, GOOD), r"width -0.001 m is outside \[0, 0.08\]"),
    (np.where(np.arange(8) == 7, 0.081, GOOD), r"width 0.081 m is outside \[0, 0.08\]"),
    (np.where(np.arange(8) == 0, 2.0, GOOD), "outside the workspace"),
    (np.where(np.arange(8) == 2, -0.01, GOOD), "outside the workspace"),
    (np.where(np.arange(8) == 2, 3.0, GOOD), "outside the workspace"),
])
def test_bad_actions_raise_value_errors_naming_the_problem(action, message):
    with pytest.raises(ValueError, match=message):
        parse_action(action)


def test_good_action_round_trips_with_a_normalised_quaternion():
    T = make_pose(rotation_about([1, -2, 0.5], 2.0), [0.1, -0.2, 0.07])
    action = make_action(T, 0.08)
    assert action.shape == (8,) and action.dtype == np.float32
    T_back, width = parse_action(action)
    assert np.allclose(T_back, T, atol=1e-6) and width == pytest.approx(0.08)
    scaled = action.astype(np.float64)
    scaled[3:7] *= 5.0                                        # any non-zero length is a rotation
    assert np.allclose(parse_action(scaled)[0], T, atol=1e-6)
    assert parse_action(GOOD)[1] == pytest.approx(0.04)
