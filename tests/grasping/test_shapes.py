"""Obstacle shapes and the box-versus-polytope separating-axis test (pure)."""
import numpy as np

from physics.placement import Y_UP
from physics.transforms import make_pose, rotation_about
from grasping.shapes import box_polytope, boxes_hit_polytope, object_polytope, prism_polytope


def _hit(centre, R, half, poly, margin=0.0):
    return bool(boxes_hit_polytope(np.array([centre], float), np.array([R], float), np.array([half], float),
                                   poly, margin)[0])


def test_box_against_box_polytope():
    unit = box_polytope(np.eye(4), [1.0, 1.0, 1.0])
    assert _hit([0.9, 0, 0], np.eye(3), [0.5, 0.5, 0.5], unit)
    assert not _hit([1.1, 0, 0], np.eye(3), [0.5, 0.5, 0.5], unit)
    assert _hit([1.05, 0, 0], np.eye(3), [0.5, 0.5, 0.5], unit, margin=0.08)
    turned = rotation_about([0, 0, 1], np.pi / 4)             # a diamond's corner reaches 0.5 + 0.707
    assert _hit([1.15, 0, 0], turned, [0.5, 0.5, 0.5], unit)
    assert not _hit([1.25, 0, 0], turned, [0.5, 0.5, 0.5], unit)
    # Edge-edge case: separated only along a cross-product axis.
    tilted = rotation_about([1, 0, 0], np.pi / 4) @ rotation_about([0, 1, 0], np.pi / 4)
    assert not _hit([1.0, 1.0, 0.0], tilted, [0.5, 0.05, 0.05], unit)


def test_prism_of_a_symmetric_object_hugs_its_cylinder_at_any_yaw():
    extents = [0.06, 0.2, 0.06]
    for yaw in (0.0, 0.4, np.pi / 4):
        T = make_pose(rotation_about([0, 0, 1], yaw) @ Y_UP, [0.0, 0.0, 0.1])
        poly = object_polytope("bottle", T, extents)
        radial = np.hypot(poly.vertices[:, 0], poly.vertices[:, 1])
        assert radial.min() >= 0.03 and radial.max() <= 0.03 / np.cos(np.pi / 12) + 1e-12
        # A thin plate 1 mm outside the cylinder along the 45-degree diagonal is clear ...
        direction = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0])
        plate = np.stack([np.cross([0, 0, 1], direction), [0, 0, 1], direction], 1)
        assert not _hit(direction * 0.0325, plate, [0.05, 0.05, 0.0005], poly)
        # ... which the box of the same extents does not allow unless it happens to face the plate.
        box_hit = _hit(direction * 0.0325, plate, [0.05, 0.05, 0.0005], box_polytope(T, extents))
        assert box_hit == (yaw != np.pi / 4)
    assert np.allclose(object_polytope("mug", np.eye(4), [0.1, 0.09, 0.07]).vertices,
                       box_polytope(np.eye(4), [0.1, 0.09, 0.07]).vertices)


def test_prism_needs_an_even_side_count():
    import pytest
    with pytest.raises(ValueError, match="even"):
        prism_polytope(np.eye(4), 0.03, 0.1, sides=5)
