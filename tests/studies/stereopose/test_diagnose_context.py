"""The diagnosis' scene context (other glass in the crop, tilt, groups) and the mixed scene kind."""
from __future__ import annotations

import numpy as np
import pytest

from perception.crops import CropBox
from physics.transforms import rot_y
from studies.scene_cache import only_category, scene_categories
from studies.stereopose.diagnose_context import context_record, other_glass_fraction, tilt_deg
from studies.stereopose.diagnose_groups import group_figures


def test_other_glass_fraction_counts_other_instances_inside_the_box_only():
    mask = np.zeros((100, 100), np.uint8)
    mask[20:40, 20:40] = 1   # the object itself
    mask[20:40, 40:50] = 2   # a neighbour inside the box: 200 of 40 x 40 pixels
    mask[80:90, 80:90] = 3   # outside the box
    box = CropBox(10.0, 10.0, 40.0)
    assert other_glass_fraction(mask, box, 1, side=40) == pytest.approx(200 / 1600)
    assert other_glass_fraction(mask, box, 2, side=40) == pytest.approx(400 / 1600)
    # a box reaching past the image: outside pixels are background
    assert other_glass_fraction(mask, CropBox(70.0, 70.0, 40.0), 1, side=40) == pytest.approx(100 / 1600)


def camera_looking_down(elevation_deg: float) -> np.ndarray:
    """T_world_camera of a camera whose optical axis points down at `elevation_deg` (OpenCV axes)."""
    e = np.radians(elevation_deg)
    forward = np.array([0.0, np.cos(e), -np.sin(e)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, :3] = np.stack([right, down, forward], axis=1)
    return T


def test_tilt_is_the_angle_between_the_object_axis_and_world_up():
    T_wc = camera_looking_down(50.0)
    upright_in_camera = T_wc[:3, :3].T @ np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # object y -> world z
    assert tilt_deg(upright_in_camera, T_wc) == pytest.approx(0.0, abs=1e-6)
    assert tilt_deg(upright_in_camera @ rot_y(1.0), T_wc) == pytest.approx(0.0, abs=1e-6)  # yaw keeps it upright
    lying = upright_in_camera @ np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # turned 90 deg about x
    assert tilt_deg(lying, T_wc) == pytest.approx(90.0, abs=1e-6)


def record(pose_ok: bool, tilt_rot: bool, visible: float, other: float) -> dict:
    R = np.eye(3) if not tilt_rot else np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    box = CropBox(-0.5, -0.5, 10.0)  # pixel edges of the 10 x 10 image
    mask = np.zeros((10, 10), np.uint8)
    mask[: int(round(other * 10))] = 2
    T_wc = np.eye(4)
    T_wc[:3, :3] = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # camera y -> world z: R = I stands upright
    r = context_record({"slot": 1, "R": R, "visible_fraction": visible}, (box, box), (mask, mask), T_wc)
    return {**r, "network": {"within_10deg_5cm": pose_ok, "rot_deg": 5.0 if pose_ok else 30.0, "trans_cm": 1.0},
            "mae_front": [0.01, 0.02, 0.03], "spread_ratio": 0.9, "yaw_deg": 4.0}


def test_group_figures_split_the_poses_by_pose_occlusion_and_crop_content():
    records = [record(True, False, 1.0, 0.0), record(True, False, 0.95, 0.0),
               record(False, True, 0.5, 0.3), record(False, False, 0.7, 0.1)]
    assert records[0]["groups"] == {"pose": "upright", "occlusion": "unoccluded", "crop_content": "no_other_glass"}
    assert records[2]["groups"] == {"pose": "tipped", "occlusion": "heavily_occluded",
                                    "crop_content": "much_other_glass"}
    g = group_figures(records)
    assert g["pose"]["upright"]["objects"] == 3 and g["pose"]["upright"]["within_10deg_5cm"] == pytest.approx(2 / 3)
    assert g["pose"]["tipped"]["within_10deg_5cm"] == 0.0
    assert g["occlusion"]["unoccluded"]["within_10deg_5cm"] == 1.0
    assert g["occlusion"]["partly_occluded"]["objects"] == 1
    assert g["crop_content"]["some_other_glass"]["objects"] == 1
    assert g["context"]["tipped"] == pytest.approx(0.25)
    assert g["context"]["other_glass_fraction"]["mean"] == pytest.approx(0.1, abs=0.01)  # resampled to 64 px


def test_mixed_scenes_draw_every_category_and_measure_one():
    assert scene_categories("single", "mug") == ("mug",)
    assert scene_categories("mixed", "mug") == ("bottle", "cup", "mug")
    with pytest.raises(ValueError, match="scene kind"):
        scene_categories("mugs", "mug")
    info = {"objects": [{"category": "mug", "slot": 1}, {"category": "bottle", "slot": 2}], "maps": {}}
    assert [o["slot"] for o in only_category(info, "bottle")["objects"]] == [2]
    assert len(info["objects"]) == 2 and "maps" in only_category(info, "mug")
