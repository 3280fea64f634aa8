"""Category templates: scaled by extents, posed by a pose, fingers where they should be (pure)."""
import numpy as np
import pytest

from physics.placement import Y_UP
from physics.transforms import make_pose, rotation_about
from grasping.config import MAX_OPENING, GripperConfig
from grasping.geometry import gripper_boxes
from grasping.templates import TemplateConfig, category_templates

CUP_EXTENTS = np.array([0.066, 0.11, 0.066])
MUG_EXTENTS = np.array([0.1, 0.09, 0.066])


def _pads(T_tcp, width):
    """World centres of the two finger pads (inner faces) at the TCP's height along z."""
    return T_tcp[:3, 3] + 0.5 * width * T_tcp[:3, 0], T_tcp[:3, 3] - 0.5 * width * T_tcp[:3, 0]


def test_posed_cup_side_templates_put_the_pads_across_the_diameter():
    centre = np.array([0.1, -0.05, 0.055])
    T_world_cup = make_pose(rotation_about([0, 0, 1], 0.4) @ Y_UP, centre)   # standing, yawed
    config = TemplateConfig()
    side = [t for t in category_templates("cup", CUP_EXTENTS, config) if t.kind == "side"]
    openings = {MAX_OPENING, min(MAX_OPENING, CUP_EXTENTS[0] + 2 * config.side_clearance)}
    assert len(side) == len(openings) * len(config.cup_heights) * config.azimuths * len(config.side_tilts_deg)
    for t in side:
        T = T_world_cup @ t.T_object_tcp
        tilts = -np.sin(np.deg2rad(config.side_tilts_deg))
        assert np.min(np.abs(T[2, 2] - tilts)) < 1e-9          # horizontal or tilted along the axis ...
        assert abs(T[2, 0]) < 1e-9                            # ... closing across the vertical axis
        assert np.hypot(*(T[:2, 3] - centre[:2])) < 1e-9      # TCP on the axis
        expected_z = centre[2] - 0.5 * CUP_EXTENTS[1] + t.height * CUP_EXTENTS[1]
        assert T[2, 3] == pytest.approx(expected_z)
        for pad in _pads(T, t.width):
            assert np.hypot(*(pad[:2] - centre[:2])) == pytest.approx(0.5 * t.width)
            assert 0.5 * t.width > 0.5 * CUP_EXTENTS[0]         # pads outside the body before closing
        assert t.width <= MAX_OPENING


def test_posed_cup_rim_templates_straddle_the_wall_from_above():
    centre = np.array([0.0, 0.0, 0.055])
    T_world_cup = make_pose(Y_UP, centre)
    config = TemplateConfig()
    rims = [t for t in category_templates("cup", CUP_EXTENTS, config) if t.kind == "rim"]
    assert len(rims) == config.azimuths * len(config.rim_openings)
    wall_radius = 0.5 * CUP_EXTENTS[0] - 0.5 * config.rim_wall
    for t in rims:
        T = T_world_cup @ t.T_object_tcp
        assert T[:3, 2] == pytest.approx([0, 0, -1])           # straight down
        assert np.hypot(*T[:2, 3]) == pytest.approx(wall_radius)
        assert T[2, 3] == pytest.approx(centre[2] + 0.5 * CUP_EXTENTS[1] - config.rim_depth)
        inner, outer = sorted(_pads(T, t.width), key=lambda q: np.hypot(*q[:2]))
        assert np.hypot(*inner[:2]) < wall_radius - 0.5 * config.rim_wall   # one pad inside the wall
        assert np.hypot(*outer[:2]) > 0.5 * CUP_EXTENTS[0]                  # one outside


def test_mug_templates_keep_away_from_the_handle():
    templates = category_templates("mug", MUG_EXTENTS)
    axis_x = -0.5 * MUG_EXTENTS[0] + 0.5 * MUG_EXTENTS[2]
    kinds = {t.kind for t in templates}
    assert kinds == {"side", "rim", "handle"}
    for t in templates:
        T = t.T_object_tcp
        if t.kind == "side":
            assert T[0, 3] == pytest.approx(axis_x)
            assert T[0, 2] > 0.6                                 # approach toward +x: from behind the body
        elif t.kind == "rim":
            assert T[0, 3] - axis_x < 0.5 * 0.5 * MUG_EXTENTS[2]  # rim point not on the handle side
        else:
            assert T[0, 3] > 0.5 * MUG_EXTENTS[0] - 0.01         # on the handle's outer bar
            assert T[:3, 0] == pytest.approx([0, 0, 1])          # closing across the bar


def test_bottle_templates_span_the_body_below_the_shoulder_and_all_azimuths():
    extents = np.array([0.06, 0.22, 0.06])
    templates = category_templates("bottle", extents)
    assert {t.kind for t in templates} == {"side"}
    assert max(t.height for t in templates) <= 0.4
    outward = np.array([-t.T_object_tcp[:3, 2] for t in templates])
    angles = np.unique(np.round(np.arctan2(-outward[:, 2], outward[:, 0]), 6))
    assert len(angles) == TemplateConfig().azimuths


def test_finger_boxes_follow_the_opening():
    T = make_pose(np.eye(3), [0, 0, 0.1])
    boxes = gripper_boxes(T, 0.05, GripperConfig())
    assert boxes["finger_a"].centre[0] - boxes["finger_a"].half[0] == pytest.approx(0.025)
    assert boxes["finger_b"].centre[0] + boxes["finger_b"].half[0] == pytest.approx(-0.025)
    assert boxes["palm"].centre[2] < 0.1 - GripperConfig().finger_back


def test_bad_extents_or_category_raise():
    with pytest.raises(ValueError, match="extents"):
        category_templates("cup", [0.05, -0.1, 0.05])
    with pytest.raises(ValueError, match="unknown category"):
        category_templates("bowl", CUP_EXTENTS)
