"""The per-object diagnosis on exact ray-cast NOCS: perfect NOCS give zero error and a solved ceiling;
NOCS rotated about the mug's body axis and squeezed toward it give back that yaw and that ratio."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from assets import model_points_nocs
from studies.stereopose.diagnose_objects import axis_scaled, diagnose_object, object_axis
from studies.stereopose.diagnose_stats import rotate_xz
from perception.stereopose.solver_types import SolverConfig, StereoCorrespondences
from tests.conftest import true_pose

MUG = 2


@pytest.fixture(scope="module")
def mug_case(scene):  # noqa: F811
    """(solver input with exact NOCS at every mug pixel, the object's truth, the maps)."""
    _, spec, left, right = scene
    maps, uv, nocs = {}, {}, {}
    for name, view in (("left", left), ("right", right)):
        maps[f"{name}_front"], maps[f"{name}_back"] = view.front_nocs, view.back_nocs
        maps[f"{name}_instance"] = view.instance_mask
        v, u = np.nonzero(view.instance_mask == MUG + 1)
        uv[name] = np.stack([u, v], 1).astype(float)
        nocs[name] = (view.front_nocs[v, u], view.back_nocs[v, u])
    asset = spec.objects[MUG].asset
    data = StereoCorrespondences(uv["left"], uv["right"], nocs["left"][0], nocs["right"][0], spec.rig.intrinsics.K,
                                 spec.rig.baseline, "mug", nocs["left"][1], nocs["right"][1],
                                 shape=model_points_nocs(asset))
    R, t = true_pose(spec, MUG)
    o = {"category": "mug", "instance": asset.name, "slot": MUG + 1, "R": R, "t": t, "handle_visible": True}
    return data, o, maps


def test_exact_nocs_give_zero_error_and_every_solve_succeeds(mug_case):
    data, o, maps = mug_case
    rec = diagnose_object(data, o, maps, SolverConfig())
    np.testing.assert_allclose(rec["mae_front"], 0, atol=1e-6)
    np.testing.assert_allclose(rec["mae_back"], 0, atol=1e-6)
    assert rec["spread_ratio"] == pytest.approx(1.0, abs=1e-6) and rec["yaw_deg"] == pytest.approx(0.0, abs=1e-4)
    assert rec["handle_direction"] in ("toward", "sideways", "away")
    for name in ("network", "exact_nocs", "network_unrotated_unsqueezed", "true_xz_network_y"):
        assert rec[name]["within_10deg_5cm"], (name, rec[name])
    assert rec["network"]["rescale"] == pytest.approx(1.0, abs=0.02)


def test_a_known_yaw_and_squeeze_about_the_body_axis_are_measured_and_their_removal_restores_the_pose(mug_case):
    data, o, truth = mug_case
    axis, _ = object_axis("mug", o["instance"])
    theta, squeeze = np.radians(50.0), 0.6

    def distort(q):
        return axis_scaled(rotate_xz(q, -theta, axis), axis, squeeze)
    maps = ("left_front", "right_front", "left_back", "right_back")
    bad = replace(data, **{k: distort(getattr(data, k)) for k in maps})
    rec = diagnose_object(bad, o, truth, SolverConfig())
    assert rec["yaw_deg"] == pytest.approx(50.0, abs=1e-6)
    assert rec["spread_ratio"] == pytest.approx(squeeze, rel=1e-6)
    assert rec["mae_front"][1] == pytest.approx(0.0, abs=1e-9)   # y untouched
    assert min(rec["mae_front"][0], rec["mae_front"][2]) > 0.01
    assert not rec["network"]["within_10deg_5cm"]
    assert rec["network_unrotated_unsqueezed"]["within_10deg_5cm"]
    assert rec["true_xz_network_y"]["within_10deg_5cm"] and rec["exact_nocs"]["within_10deg_5cm"]


def test_a_view_canonical_mug_is_scored_in_its_canonical_frame_and_its_final_pose_in_the_object_frame(mug_case):
    """With the yaw head the network's mug NOCS are view-canonical: exact canonical NOCS score zero
    error and a correct canonical pose, and the estimator's final pose is scored against the
    object's own pose with the classifier's yaw error."""
    from perception.stereopose.crop_samples import canonical_yaw, rotate_nocs
    from perception.stereopose.solver import solve
    from perception.stereopose.yaw import decanonicalise
    from physics.transforms import rot_y

    data, o, truth = mug_case
    yaw = canonical_yaw(o["R"], o["t"])
    R_y = rot_y(yaw)
    keys = ("left_front", "right_front", "left_back", "right_back")
    canonical = replace(data, shape=(data.shape - 0.5) @ R_y + 0.5,
                        **{k: rotate_nocs(getattr(data, k), R_y, getattr(data, k).any(axis=1)) for k in keys})
    solved = solve(canonical, SolverConfig())
    wrong_yaw = np.radians(30.0)
    final = decanonicalise(solved, yaw + wrong_yaw, canonical.shape, "span")
    rec = diagnose_object(canonical, o, truth, SolverConfig(), canonical=True, final=final)
    np.testing.assert_allclose(rec["mae_front"], 0, atol=1e-6)
    assert rec["network"]["within_10deg_5cm"] and rec["network"]["rot_deg"] < 1.0
    assert rec["yaw_error_deg"] == pytest.approx(30.0, abs=1e-6)
    assert rec["network_final"]["rot_deg"] == pytest.approx(30.0, abs=1.0)
    right = diagnose_object(canonical, o, truth, SolverConfig(), canonical=True,
                            final=decanonicalise(solved, yaw, canonical.shape, "span"))
    assert right["network_final"]["within_10deg_5cm"] and abs(right["yaw_error_deg"]) < 1e-6
    # read as an object-frame prediction (no yaw head), the same canonical NOCS are a wrong pose
    assert diagnose_object(canonical, o, truth, SolverConfig())["network"]["rot_deg"] > 5.0
