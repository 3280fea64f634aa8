"""The diagnoses' shared scene: the three-object test scene with exact ray-cast maps (no path tracing)."""
from __future__ import annotations

import numpy as np
import pytest

from assets import CATEGORIES
from envs.gt_maps import view_truth
from envs.mitsuba_scene import RenderConfig
from envs.renderer import StereoRenderer
from tests.envs.render_fixtures import small_rig, three_object_scene

W, H = 320, 240


@pytest.fixture(scope="module")
def scene():
    """(obs dict, info with 'objects' and 'maps') of the three-object scene: masks, exact depth and NOCS."""
    renderer = StereoRenderer(RenderConfig(width=W, height=H, spp=1, max_objects=4), sensor="none")
    spec = three_object_scene(small_rig(W, H), seed=0)
    renderer.scene.load(spec)
    rig = spec.rig
    left, right = (view_truth(renderer.caster, spec.objects, rig.intrinsics, T, with_back=False)
                   for T in (rig.T_world_left, rig.T_world_right))
    category = np.full(4, -1)
    category[:3] = [CATEGORIES.index(o.asset.category) for o in spec.objects]
    obs = {"left_rgb": np.zeros((H, W, 3), np.uint8), "right_rgb": np.zeros((H, W, 3), np.uint8),
           "depth": np.zeros((H, W), np.float32), "instance_mask": left.instance_mask,
           "instance_mask_right": right.instance_mask, "category": category, "K": rig.intrinsics.K,
           "baseline": np.array([rig.baseline]), "T_world_camera": rig.T_world_left}
    objects = []
    for k, o in enumerate(spec.objects):
        T = np.linalg.inv(rig.T_world_left) @ o.T_world_object
        objects.append({"slot": k + 1, "category": o.asset.category, "instance": o.asset.name, "R": T[:3, :3],
                        "t": T[:3, 3], "extents": o.asset.extents, "pixels": left.objects[k].pixels,
                        "handle_visible": left.objects[k].handle_visible})
    maps = {"depth_gt": left.depth, "left_front": left.front_nocs, "left_instance": left.instance_mask}
    return obs, {"objects": objects, "maps": maps}
