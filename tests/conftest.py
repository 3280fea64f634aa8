"""Shared test set-up.

- A cache directory of the tests' own (V-HACD hulls, backend probe). It persists between local
  runs (under .cache/, ignored by git) so repeated runs skip the decompositions; tests that need a
  cold cache point TGRASP_CACHE_DIR at a temporary directory.
- The solver tests' scene (`scene`, `true_pose`, `dense_input`): exact NOCS of a hand-placed bottle,
  cup and mug, used by the solver, pose-score and diagnosis tests.
"""
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("TGRASP_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".cache" / "tests"))

SOLVER_W, SOLVER_H = 320, 240


@pytest.fixture(scope="module")
def scene():
    """(renderer, spec, left ViewTruth, right ViewTruth) of the hand-placed three-object scene at
    SOLVER_W x SOLVER_H, with exact ray-cast truth maps (the solver tests' input)."""
    from envs.gt_maps import view_truth
    from envs.mitsuba_scene import RenderConfig
    from envs.renderer import StereoRenderer
    from tests.envs.render_fixtures import small_rig, three_object_scene

    renderer = StereoRenderer(RenderConfig(width=SOLVER_W, height=SOLVER_H, spp=1, max_objects=4), sensor="none")
    spec = three_object_scene(small_rig(SOLVER_W, SOLVER_H), seed=0)
    renderer.scene.load(spec)
    rig = spec.rig
    left = view_truth(renderer.caster, spec.objects, rig.intrinsics, rig.T_world_left)
    right = view_truth(renderer.caster, spec.objects, rig.intrinsics, rig.T_world_right)
    return renderer, spec, left, right


def true_pose(spec, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of object k in the left camera frame."""
    T = np.linalg.inv(spec.rig.T_world_left) @ spec.objects[k].T_world_object
    return T[:3, :3], T[:3, 3]


def dense_input(scene, k: int, with_back: bool = True):
    """Every mask pixel of object k in both views with its exact front (and back) NOCS."""
    from assets import model_points_nocs
    from perception.stereopose.solver_types import StereoCorrespondences

    _, spec, left, right = scene
    arrays = {}
    for name, view in (("left", left), ("right", right)):
        v, u = np.nonzero(view.instance_mask == k + 1)
        arrays[name] = (np.stack([u, v], 1).astype(float), view.front_nocs[v, u], view.back_nocs[v, u])
    asset = spec.objects[k].asset
    return StereoCorrespondences(arrays["left"][0], arrays["right"][0], arrays["left"][1], arrays["right"][1],
                                 spec.rig.intrinsics.K, spec.rig.baseline, asset.category,
                                 arrays["left"][2] if with_back else None, arrays["right"][2] if with_back else None,
                                 shape=model_points_nocs(asset))
