"""What surrounds an object in its scene, for the StereoPose diagnosis: other glass in its crops,
occlusion and whether it stands upright.

- `other_glass_fraction`: the fraction of a crop box's pixels that belong to other instances;
- `tilt_deg`: the angle between the object's axis (+y, docs/design.md §frames) and the world's up (+z);
- `context_groups`: the group names of one object for each factor (pose, occlusion, crop content).
"""
from __future__ import annotations

import numpy as np

from perception.crops import CropBox, crop_image

UPRIGHT_MAX_TILT_DEG = 30.0
"""An object whose axis is within this angle of the world's up stands upright; others are tipped."""
OCCLUSION_EDGES = (0.6, 0.9)
"""Visible fractions (first-hit over amodal pixels) below which an object is heavily / partly occluded."""
CROP_EDGES = (0.02, 0.15)
"""Other-instance crop fractions at or above which a crop holds some / much other glass."""
CONTENT_SIDE = 64
"""Side (px) at which the crop's instance mask is resampled to count other-instance pixels."""
FACTORS = ("pose", "occlusion", "crop_content")


def other_glass_fraction(instance_mask: np.ndarray, box: CropBox, slot: int, side: int = CONTENT_SIDE) -> float:
    """Fraction of the crop `box`'s pixels (nearest-resampled to side x side) whose instance is
    neither the background (0) nor `slot`; pixels outside the image count as background."""
    crop = crop_image(np.asarray(instance_mask, np.uint8), box, side, nearest=True)
    return float(np.mean((crop != 0) & (crop != slot)))


def tilt_deg(R_camera_object: np.ndarray, T_world_camera: np.ndarray) -> float:
    """Angle (deg, [0, 180]) between the object's +y axis in the world and the world's +z."""
    axis = np.asarray(T_world_camera, float)[:3, :3] @ np.asarray(R_camera_object, float)[:, 1]
    return float(np.degrees(np.arccos(np.clip(axis[2] / np.linalg.norm(axis), -1.0, 1.0))))


def pose_group(tilt: float) -> str:
    return "upright" if tilt <= UPRIGHT_MAX_TILT_DEG else "tipped"


def occlusion_group(visible_fraction: float) -> str:
    heavy, partly = OCCLUSION_EDGES
    return "heavily_occluded" if visible_fraction < heavy else "partly_occluded" if visible_fraction < partly \
        else "unoccluded"


def crop_group(fraction: float) -> str:
    some, much = CROP_EDGES
    return "much_other_glass" if fraction >= much else "some_other_glass" if fraction >= some else "no_other_glass"


def context_record(o: dict, boxes: tuple[CropBox, CropBox], masks: tuple[np.ndarray, np.ndarray],
                   T_world_camera: np.ndarray) -> dict:
    """The context fields of one object: other_glass_fraction (mean of the left and right crops and
    each), visible_fraction, tilt_deg, and the group of each of FACTORS."""
    per_view = [other_glass_fraction(m, b, o["slot"]) for m, b in zip(masks, boxes)]
    tilt = tilt_deg(o["R"], T_world_camera)
    other = float(np.mean(per_view))
    visible = float(o["visible_fraction"])
    return {"other_glass_fraction": other, "other_glass_fraction_views": per_view, "visible_fraction": visible,
            "tilt_deg": tilt, "groups": {"pose": pose_group(tilt), "occlusion": occlusion_group(visible),
                                         "crop_content": crop_group(other)}}
