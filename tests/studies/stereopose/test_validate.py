"""Validation plumbing: grid parsing, AP / recall per score, the choice rule, the scene cache and its seeds."""
from __future__ import annotations

import json

import numpy as np
import pytest

from studies.scene_cache import (
    VALIDATION_SEED,
    load_scene,
    parse_render_overrides,
    save_scene,
    scene_seed,
)
from studies.stereopose.validate import (
    ap_table,
    choose,
    grid_points,
    parse_grid,
    point_name,
)
from perception.stereopose.solver_types import SolverConfig


def test_grid_parsing_adds_the_defaults_and_refuses_unknown_fields():
    grid = parse_grid(["max_rescale=0.2, 0.5", "pnp_reproj_px=3,8"])
    assert grid == {"max_rescale": [0.2, 0.5], "pnp_reproj_px": [3, 8]}
    points = grid_points(grid, SolverConfig(max_rescale=0.3, pnp_reproj_px=5.0))
    assert len(points) == 9 and {"max_rescale": 0.3, "pnp_reproj_px": 5.0} in points
    assert len(grid_points({"pnp_reproj_px": [3, 5]}, SolverConfig(pnp_reproj_px=5.0))) == 2  # 5 is the default 5.0
    assert point_name(grid_points({"pnp_reproj_px": [5]}, SolverConfig(pnp_reproj_px=5.0))[0]) == "pnp_reproj_px=5.0"
    assert point_name({"max_rescale": 0.3}) == "max_rescale=0.3"
    with pytest.raises(ValueError, match="FIELD one of"):
        parse_grid(["max_rescael=0.2"])
    with pytest.raises(ValueError, match="FIELD=V1,V2"):
        parse_grid(["max_rescale="])


def row(category, good, signal):
    """A solved validation record: within 10deg/5cm when good, every score signal = `signal`."""
    signals = {"pnp_inlier_ratio": signal, "left_inlier_ratio": 1 - signal, "right_inlier_ratio": 1 - signal,
               "triangulation_inlier_ratio": 1 - signal, "axis_agreement": 1 - signal, "rescale": 1.0}
    return {"category": category, "solved": True, "rot_deg": 2.0 if good else 40.0, "trans_cm": 1.0,
            "iou3d": 0.8, "signals": signals}


def test_a_score_that_ranks_good_poses_first_closes_the_ap_recall_gap():
    # good poses have a low PnP inlier ratio and high stereo consistency: pnp_inliers ranks them last
    rows = [row("mug", True, 0.2), row("mug", True, 0.3), row("mug", False, 0.9), row("mug", False, 0.8),
            {"category": "mug", "solved": False, "reason": "PnP failed"}]
    pnp, stereo = ap_table(rows, "pnp_inliers"), ap_table(rows, "stereo_inliers")
    assert pnp["mug"]["recall_10deg5cm"] == stereo["mug"]["recall_10deg5cm"] == pytest.approx(40.0)
    assert stereo["mug"]["10deg5cm"] == pytest.approx(40.0) and stereo["mug"]["gap_10deg5cm"] == pytest.approx(0.0)
    assert pnp["mug"]["10deg5cm"] < 25 and pnp["mug"]["gap_10deg5cm"] > 15
    assert pnp["mug"]["3D25"] == pytest.approx(80.0)  # every solved pose has IoU 0.8: ranking does not matter
    assert stereo["mean"]["table_mean"] > pnp["mean"]["table_mean"]


def test_choice_takes_the_smallest_gap_then_the_best_grid_point():
    def tables(gap_pnp, gap_stereo, mean):
        from perception.stereopose.pose_score import SCORES
        out = {s: {"mean": {"gap_10deg5cm": 50.0, "table_mean": 0.0}} for s in SCORES}
        out["pnp_inliers"] = {"mean": {"gap_10deg5cm": gap_pnp, "table_mean": mean}}
        out["stereo_inliers"] = {"mean": {"gap_10deg5cm": gap_stereo, "table_mean": mean}}
        return out
    t = {"max_rescale=0.3": tables(10.0, 4.0, 20.0), "max_rescale=0.5": tables(12.0, 5.0, 22.0)}
    assert choose(t, "max_rescale=0.3", "pnp_inliers", tolerance=0.0) == ("stereo_inliers", "max_rescale=0.5")
    assert choose(t, "max_rescale=0.3", "pnp_inliers", tolerance=3.0) == ("stereo_inliers", "max_rescale=0.3")
    t["max_rescale=0.5"]["stereo_inliers"]["mean"]["table_mean"] = 20.0  # a tie keeps the default
    assert choose(t, "max_rescale=0.3", "pnp_inliers", tolerance=0.0) == ("stereo_inliers", "max_rescale=0.3")
    # within the tolerance, the point changing fewer defaults wins over a slightly better one
    two = {p: tables(10.0, 4.0, m) for p, m in (("a=1,b=1", 20.0), ("a=2,b=1", 25.0), ("a=2,b=2", 25.5))}
    assert choose(two, "a=1,b=1", "pnp_inliers", tolerance=1.0)[1] == "a=2,b=1"
    assert choose(two, "a=1,b=1", "pnp_inliers", tolerance=0.1)[1] == "a=2,b=2"


def test_scene_files_round_trip(tmp_path):
    obs = {"left_rgb": np.arange(12, dtype=np.uint8).reshape(2, 2, 3), "baseline": np.array([0.12])}
    info = {"objects": [{"slot": 1, "category": "mug", "instance": "mug-train-004", "R": np.eye(3),
                         "t": np.array([0.0, 0.1, 0.7]), "extents": np.ones(3), "handle_visible": np.bool_(True),
                         "visible_fraction": 0.5, "pixels": np.int64(321)}],
            "maps": {"left_front": np.full((2, 2, 3), 0.25, np.float32)}}
    save_scene(tmp_path / "s.npz", obs, info)
    obs2, info2 = load_scene(tmp_path / "s.npz")
    np.testing.assert_array_equal(obs2["left_rgb"], obs["left_rgb"])
    np.testing.assert_array_equal(info2["maps"]["left_front"], info["maps"]["left_front"])
    o = info2["objects"][0]
    assert o["pixels"] == 321 and o["handle_visible"] is True and o["instance"] == "mug-train-004"
    np.testing.assert_array_equal(o["t"], info["objects"][0]["t"])


def test_render_overrides_parse_json_values():
    assert parse_render_overrides(["denoise=false", "spp=8"]) == (("denoise", False), ("spp", 8))
    with pytest.raises(ValueError, match="FIELD=VALUE"):
        parse_render_overrides(["denoise"])


def test_validation_scenes_are_not_training_scenes():
    """perception.stereopose.datagen's scene i draws from Generator(SeedSequence([0, i])); no validation
    scene's generator (env reset with scene_seed) starts in the same state."""
    def state(seed) -> str:
        return json.dumps(np.random.default_rng(seed).bit_generator.state, sort_keys=True)
    training = {state([0, i]) for i in range(2000)}
    assert not {state(scene_seed(VALIDATION_SEED, i)) for i in range(500)} & training
    assert scene_seed(VALIDATION_SEED, 3) != scene_seed(0, 3)  # nor the benchmark's / diagnosis' stream


def test_runs_render_as_the_checkpoint_was_trained_unless_told_otherwise(tmp_path):
    from envs.render_settings import RAW_16SPP_RENDER, write_render_settings
    from studies.scene_cache import render_choice

    assert render_choice(tmp_path, None, ["denoise=true"], True) == (None, (("denoise", True),))  # no record
    write_render_settings(tmp_path, RAW_16SPP_RENDER)
    spp, overrides = render_choice(tmp_path, None, [], True)
    assert spp == 16 and dict(overrides)["denoise"] is False and dict(overrides)["sample_dark_lights"] is True
    spp, overrides = render_choice(tmp_path, 8, ["denoise=true"], True)
    assert spp == 8 and dict(overrides)["denoise"] is True  # explicit settings win
    assert render_choice(tmp_path, None, [], False) == (None, ())


def test_umeyama_rows_without_pose_score_signals_rank_by_the_solvers_own_score():
    rows = [dict(row("bottle", good, 0.5), signals={"rescale": None}, solver_score=s)
            for good, s in ((True, 0.9), (False, 0.1), (True, 0.8))]
    for score in ("pnp_inliers", "stereo_yaw"):
        assert ap_table(rows, score)["bottle"]["10deg5cm"] == pytest.approx(100 * 2 / 3)  # both good ones first
    rows[1]["solver_score"] = 0.95
    assert ap_table(rows, "pnp_inliers")["bottle"]["10deg5cm"] < 100 * 2 / 3
