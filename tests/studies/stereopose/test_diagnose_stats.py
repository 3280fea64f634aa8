"""The diagnosis statistics on synthetic NOCS with a known yaw, squeeze and per-channel error."""
from __future__ import annotations

import numpy as np
import pytest

from assets import make_asset
from studies.stereopose.diagnose import summarize_category
from studies.stereopose.diagnose_stats import (
    best_fit_yaw,
    body_axis_nocs,
    channel_mae,
    distribution,
    handle_direction,
    rotate_xz,
    spread_ratio_xz,
)
from physics.transforms import rot_y as rotation_y

AXIS = np.array([0.42, 0.5])


def ring(n: int = 400, seed: int = 0) -> np.ndarray:
    """NOCS points on an off-centre cylinder about AXIS (a mug body), radius 0.2, y in [0.2, 0.8]."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-np.pi, np.pi, n)
    r = rng.uniform(0.15, 0.2, n)
    return np.stack([AXIS[0] + r * np.cos(phi), rng.uniform(0.2, 0.8, n), AXIS[1] + r * np.sin(phi)], 1)


@pytest.mark.parametrize("theta_deg, squeeze", [(37.0, 0.55), (-120.0, 0.85), (0.0, 1.0), (170.0, 0.3)])
def test_known_yaw_and_squeeze_are_recovered(theta_deg, squeeze):
    true = ring()
    # the prediction: the truth rotated by -theta about the axis and squeezed toward it
    rotated = rotate_xz(true, -np.radians(theta_deg), AXIS)
    pred = rotated.copy()
    pred[:, [0, 2]] = AXIS + squeeze * (rotated[:, [0, 2]] - AXIS)
    assert spread_ratio_xz(pred, true, AXIS) == pytest.approx(squeeze, rel=1e-9)
    assert np.degrees(best_fit_yaw(pred, true, AXIS)) == pytest.approx(theta_deg, abs=1e-7)
    # the fitted rotation undoes it: rotating the prediction back aligns the directions exactly
    back = rotate_xz(pred, best_fit_yaw(pred, true, AXIS), AXIS)
    np.testing.assert_allclose(back[:, [0, 2]] - AXIS, squeeze * (true[:, [0, 2]] - AXIS), atol=1e-12)


def test_rotate_xz_matches_a_rotation_about_y_through_the_axis():
    q = ring(20)
    theta = 0.7
    centre = np.array([AXIS[0], 0.0, AXIS[1]])
    expected = (q - centre) @ rotation_y(theta).T + centre
    np.testing.assert_allclose(rotate_xz(q, theta, AXIS), expected, atol=1e-12)


def test_yaw_about_the_wrong_centre_is_not_the_true_yaw():
    true = ring()
    pred = rotate_xz(true, -np.radians(40), AXIS)
    assert abs(np.degrees(best_fit_yaw(pred, true, np.array([0.5, 0.5]))) - 40) > 1


def test_channel_mae_per_channel():
    true = ring(100)
    pred = true + np.array([0.1, -0.05, 0.0])
    np.testing.assert_allclose(channel_mae(pred, true), [0.1, 0.05, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        channel_mae(pred[:, :2], true[:, :2])


def test_body_axis_of_a_mug_is_off_centre_toward_minus_x():
    mug = make_asset("mug", "test", 3)
    axis, radius = body_axis_nocs(mug.vertices, mug.part_labels, mug.faces, mug.nocs_scale)
    assert axis[0] < 0.45 and axis[1] == pytest.approx(0.5, abs=1e-9)
    body = mug.to_nocs(mug.vertices[np.unique(mug.faces[mug.part_labels == 0])])
    dist = np.linalg.norm(body[:, [0, 2]] - axis, axis=1)
    assert dist.max() == pytest.approx(radius, rel=0.02)  # a 64-gon: vertex radius vs its x extent
    handle = mug.to_nocs(mug.vertices[np.unique(mug.faces[mug.part_labels == 1])])
    assert np.linalg.norm(handle[:, [0, 2]] - axis, axis=1).max() > 1.2 * radius


@pytest.mark.parametrize("yaw_deg, expected", [(0, "toward"), (30, "toward"), (-40, "toward"), (90, "sideways"),
                                               (-100, "sideways"), (180, "away"), (-150, "away")])
def test_handle_direction_relative_to_the_camera(yaw_deg, expected):
    # object 1 m in front of the camera; at yaw 0 its +x (handle) points back at the camera
    t = np.array([0.0, 0.0, 1.0])
    to_camera_yaw = rotation_y(np.radians(90))  # maps +x to -z (toward the camera at the origin)
    R = to_camera_yaw @ rotation_y(np.radians(yaw_deg))
    assert handle_direction(R, t) == expected


def test_distribution_ignores_non_finite_values():
    d = distribution([1.0, 2.0, 3.0, np.nan, None])
    assert d["n"] == 3 and d["median"] == 2.0 and d["mean"] == 2.0
    assert distribution([])["median"] is None


def test_summary_counts_rescale_rejections_and_handle_classes():
    def record(k, direction, yaw, ok):
        solve = {"solved": ok, "within_10deg_5cm": ok, "rescale": k, "reason": "depth rescale failed"}
        return {"category": "mug", "mae_front": [0.1, 0.05, 0.1], "mae_back": [0.2, 0.1, 0.2], "spread_ratio": 0.5,
                "yaw_deg": yaw, "handle_direction": direction, "network": dict(solve), "exact_nocs": dict(solve)}
    recs = [record(1.5, "toward", 30, False), record(1.1, "away", 100, True), record(1.2, "away", -120, True)]
    s = summarize_category(recs, max_rescale=0.3)
    assert s["rescale_k"]["rejected"] == 1 and s["rescale_k"]["median"] == pytest.approx(1.2)
    assert s["handle"]["away"]["objects"] == 2 and s["handle"]["away"]["abs_yaw_deg"]["median"] == pytest.approx(110)
    assert s["fraction_above_45deg"] == pytest.approx(2 / 3)
    assert s["network"]["within_10deg_5cm"] == pytest.approx(2 / 3)
    assert s["network"]["failure_reasons"] == {"depth rescale failed": 1}
    assert s["nocs_mae_front"] == pytest.approx({"x": 0.1, "y": 0.05, "z": 0.1})
