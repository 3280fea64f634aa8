import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.iou import iou_3d, iou_oriented
from eval.rotation import (
    geodesic_deg,
    is_symmetric,
    rotation_error_deg,
    translation_error_cm,
    y_axis_angle_deg,
)
from physics.transforms import rot_y


def test_geodesic_of_known_rotations():
    assert geodesic_deg(np.eye(3), np.eye(3)) == 0.0
    assert geodesic_deg(np.eye(3), rot_y(np.radians(30))) == pytest.approx(30.0)
    assert geodesic_deg(np.eye(3), rot_y(np.pi)) == pytest.approx(180.0)
    R = Rotation.random(50, random_state=0).as_matrix()
    S = Rotation.random(50, random_state=1).as_matrix()
    arccos = np.degrees(np.arccos(np.clip((np.trace(R @ np.swapaxes(S, 1, 2), axis1=1, axis2=2) - 1) / 2, -1, 1)))
    np.testing.assert_allclose(geodesic_deg(R, S), arccos, atol=1e-6)  # the formula of docs/design.md §errors


def test_y_axis_angle_ignores_rotation_about_y():
    R = Rotation.random(random_state=2).as_matrix()
    assert y_axis_angle_deg(R, R @ rot_y(1.234)) == pytest.approx(0.0, abs=1e-9)
    tilt = Rotation.from_rotvec([np.radians(20), 0, 0]).as_matrix()
    assert y_axis_angle_deg(R, R @ tilt) == pytest.approx(20.0)


def test_symmetry_rules():
    np.testing.assert_array_equal(is_symmetric(["bottle", "cup", "mug", "mug"], [True, True, True, False]),
                                  [True, True, False, True])
    with pytest.raises(ValueError, match="bowl"):
        is_symmetric(["bowl"], [False])


def test_translation_error_in_cm():
    assert translation_error_cm([0.1, 0.2, 0.5], [0.13, 0.24, 0.5]) == pytest.approx(5.0)


def _pose_errors(category, handle_visible, R_gt, R_pred):
    t_gt, t_pred = np.array([0.05, -0.02, 0.6]), np.array([0.06, -0.02, 0.61])
    e_gt, e_pred = np.array([0.08, 0.2, 0.07]), np.array([0.085, 0.19, 0.075])
    sym = is_symmetric([category], [handle_visible])
    return (rotation_error_deg(R_gt[None], R_pred[None], sym)[0],
            iou_3d(R_gt[None], t_gt[None], e_gt[None], R_pred[None], t_pred[None], e_pred[None], sym)[0],
            iou_oriented(R_gt[None], t_gt[None], e_gt[None], R_pred[None], t_pred[None], e_pred[None], sym)[0])


@pytest.mark.parametrize("k", [1, 3, 7, 13])
def test_rotating_a_bottle_about_y_leaves_its_errors_unchanged_but_not_a_visible_handle_mug(k):
    R_gt = Rotation.random(random_state=3).as_matrix()
    R_pred = R_gt @ Rotation.from_rotvec([0.05, 0.02, -0.04]).as_matrix()
    spin = rot_y(2 * np.pi * k / 20)  # a step of the protocol's 20: the rotation set maps onto itself
    for category, visible in (("bottle", False), ("cup", False), ("mug", False)):
        before = _pose_errors(category, visible, R_gt, R_pred)
        after = _pose_errors(category, visible, R_gt, R_pred @ spin)
        np.testing.assert_allclose(after, before, atol=1e-9, err_msg=category)
    before = _pose_errors("mug", True, R_gt, R_pred)
    after = _pose_errors("mug", True, R_gt, R_pred @ spin)
    assert after[0] > before[0] + 10          # rotation error grows
    assert after[2] < before[2] - 0.02        # and the exact IoU drops


def test_symmetric_rotation_error_unchanged_for_any_angle_about_y():
    R_gt = Rotation.random(random_state=4).as_matrix()
    R_pred = R_gt @ Rotation.from_rotvec([0.1, 0.0, 0.05]).as_matrix()
    errs = [rotation_error_deg(R_gt, R_pred @ rot_y(a), True) for a in np.linspace(0, 2 * np.pi, 13)]
    np.testing.assert_allclose(errs, errs[0], atol=1e-9)
