"""Drop-pose sampling: upright cups and mugs, bottles upright or lying, no overlaps (pure, no physics)."""
import numpy as np
import pytest

from physics.config import DropConfig
from physics.placement import footprint, polygons_overlap, sample_drop_poses, sample_orientation

SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
# A tall cylinder-ish hull: axis along canonical y, radius 3 cm, height 20 cm.
ANGLES = np.linspace(0, 2 * np.pi, 16, endpoint=False)
HULL = np.concatenate([np.stack([0.03 * np.cos(ANGLES), np.full(16, y), 0.03 * np.sin(ANGLES)], 1) for y in (-0.1, 0.1)])


def test_polygon_overlap_by_separating_axes():
    assert polygons_overlap(SQUARE, SQUARE + [0.5, 0.5])
    assert not polygons_overlap(SQUARE, SQUARE + [1.5, 0.0])
    assert polygons_overlap(SQUARE, SQUARE + [1.05, 0.0], gap=0.1)


def test_cups_stand_and_bottles_sometimes_lie():
    rng = np.random.default_rng(0)
    config = DropConfig()
    cup_axes = np.array([sample_orientation("cup", rng, config)[2, 1] for _ in range(200)])
    bottle_axes = np.array([sample_orientation("bottle", rng, config)[2, 1] for _ in range(400)])
    assert cup_axes.min() > np.cos(np.deg2rad(config.max_tilt_deg)) - 1e-9
    lying = np.mean(np.abs(bottle_axes) < np.sin(np.deg2rad(config.max_tilt_deg)) + 1e-9)
    assert 0.3 < lying < 0.5                                  # bottle_lying_probability = 0.4


def test_drop_poses_do_not_overlap_and_start_just_above_the_table():
    config = DropConfig()
    poses = sample_drop_poses(["bottle"] * 5, [HULL] * 5, np.random.default_rng(1), config)
    shapes = [footprint(HULL, T[:3, :3]) + T[:2, 3] for T in poses]
    for i in range(5):
        lowest = (HULL @ poses[i][:3, :3].T + poses[i][:3, 3])[:, 2].min()
        assert config.drop_height[0] - 1e-9 <= lowest <= config.drop_height[1] + 1e-9
        assert np.all(np.abs(shapes[i]) <= np.array(config.region_half_size) + 1e-9)
        for j in range(i):
            assert not polygons_overlap(shapes[i], shapes[j], config.min_gap)


def test_too_many_objects_for_the_region_raise():
    config = DropConfig(region_half_size=(0.05, 0.05), placement_tries=20, placement_passes=2)
    with pytest.raises(ValueError, match="could not place"):
        sample_drop_poses(["cup"] * 6, [HULL] * 6, np.random.default_rng(0), config)
