"""The point-cloud rivals' diagnosis on the three-object test scene (exact ray-cast maps, no path
tracing) with a tiny random SPD checkpoint, and with that network replaced by exact, collapsed
and turned NOCS of the points it samples."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from assets import SYMMETRIC
from studies.baselines.diagnose_points import diagnose_scene, report_lines, summarize_category
from studies.baselines.diagnose_points_object import pose_figures, truth_in_crop
from studies.stereopose.diagnose_objects import axis_scaled, object_axis
from studies.stereopose.diagnose_stats import rotate_xz
from perception import Observation, make_estimator
from perception.stereopose.crop_samples import canonical_yaw, rotate_nocs
from physics.transforms import rot_y
from tests.perception.baselines.conftest import tiny_sgpa_config, tiny_spd_config

def tiny_estimator(name: str, directory):
    """`name` (spd_gtdepth or sgpa_gtdepth) on a tiny random-weight checkpoint saved under `directory`."""
    from perception.baselines.sgpa.model import SGPANet
    from perception.baselines.spd.model import SPDNet
    from perception.training.checkpoint import save_checkpoint

    torch.manual_seed(0)
    config, net = (tiny_spd_config(), SPDNet) if name == "spd_gtdepth" else (tiny_sgpa_config(), SGPANet)
    path = save_checkpoint(directory / name, net(config.model), config, {"command": "tests"})
    return make_estimator(name, checkpoint=path, device="cpu")


@pytest.fixture(scope="module")
def estimator(tmp_path_factory):
    return tiny_estimator("spd_gtdepth", tmp_path_factory.mktemp("ckpt"))


def training_targets(estimator, scene) -> list[np.ndarray]:
    """Per batch row, the NOCS the network is trained to give its sampled points (bottles, cups: canonical yaw)."""
    obs, info = scene
    net = estimator.network_pass(Observation.from_dict(obs), ground_truth=info)
    out = []
    for k, (slot, category) in enumerate(net.objects):
        q, valid = truth_in_crop(info["maps"], net.boxes[k], estimator.config.model.crop_size,
                                 net.inputs[k]["pixels"], slot)
        assert valid.all()
        o = info["objects"][slot - 1]
        R_y = rot_y(canonical_yaw(o["R"], o["t"])) if SYMMETRIC[category] else np.eye(3)
        out.append(rotate_nocs(q, R_y, valid))
    return out


def with_network(monkeypatch, estimator, nocs: list[np.ndarray]) -> None:
    """Make the estimator's network output `nocs` (per batch row) for the points it samples."""
    def forward(batch):
        q = torch.as_tensor(np.stack(nocs))
        return {"nocs": q, "reconstruction": q}
    monkeypatch.setattr(estimator.model, "forward_batch", forward)


@pytest.mark.parametrize("name", ["spd_gtdepth", "sgpa_gtdepth"])
def test_records_score_the_estimators_own_poses_and_the_exact_nocs_ceiling_is_perfect(name, scene, tmp_path):
    obs, info = scene
    estimator = tiny_estimator(name, tmp_path)
    records = diagnose_scene(estimator, obs, info, min_pixels=20)
    assert [r["category"] for r in records] == ["bottle", "cup", "mug"]
    estimates = {e.slot: e for e in estimator.estimate(Observation.from_dict(obs), ground_truth=info)}
    for r, o in zip(records, info["objects"]):
        assert r["valid_points"] == r["points"] == estimator.config.model.n_points
        ceiling = r["exact_nocs"]
        assert ceiling["within_10deg_5cm"] and ceiling["iou3d_above_0.5"], ceiling
        assert ceiling["rot_deg"] < 2.0 and ceiling["trans_cm"] < 0.5
        assert ceiling["scale_ratio"] == pytest.approx(1, abs=0.02)
        e = estimates[o["slot"]]  # the network's record is the registered estimator's pose
        symmetric = SYMMETRIC[o["category"]] or not o["handle_visible"]
        expected = pose_figures(e.R, e.t, e.extents, e.extras["scale"], o, symmetric)
        assert {k: r["network"][k] for k in expected} == pytest.approx(expected)
    assert records[2]["handle_direction"] in ("toward", "sideways", "away")
    summary = summarize_category(records[2:])
    assert summary["exact_nocs"]["within_10deg_5cm"] == 1.0
    assert sum(h["objects"] for h in summary["handle"].values()) == 1
    assert any("exact_nocs" in line for line in report_lines("mug", {**summary, "skipped": 0}))


def test_exact_nocs_measure_no_error_and_collapsed_or_turned_ones_their_squeeze_and_yaw(estimator, scene, monkeypatch):
    obs, info = scene
    targets = training_targets(estimator, scene)
    with_network(monkeypatch, estimator, targets)
    exact = diagnose_scene(estimator, obs, info, min_pixels=20)
    for r in exact:  # bottles and cups compared in the canonical frame the crop shards train on
        np.testing.assert_allclose(r["mae"], 0, atol=1e-6)
        np.testing.assert_allclose(r["std_pred"], r["std_true"], atol=1e-6)
        assert r["spread_ratio"] == pytest.approx(1.0, abs=1e-6) and r["yaw_deg"] == pytest.approx(0.0, abs=1e-4)
        assert r["network"]["within_10deg_5cm"] and r["network"]["scale_ratio"] == pytest.approx(1, abs=0.02)
    mug = info["objects"][2]
    axis, _ = object_axis("mug", mug["instance"])
    squeeze, theta = 0.2, np.radians(50.0)
    collapsed = axis_scaled(rotate_xz(targets[2], -theta, axis), axis, squeeze)
    with_network(monkeypatch, estimator, [targets[0], targets[1], collapsed])
    r = diagnose_scene(estimator, obs, info, min_pixels=20)[2]
    assert r["spread_ratio"] == pytest.approx(squeeze, rel=1e-3) and r["yaw_deg"] == pytest.approx(50.0, abs=1e-3)
    assert r["mae"][1] == pytest.approx(0.0, abs=1e-9) and min(r["mae"][0], r["mae"][2]) > 0.01
    assert max(r["std_pred"][0] / r["std_true"][0], r["std_pred"][2] / r["std_true"][2]) < 0.5
    assert not r["network"]["within_10deg_5cm"] or r["network"]["scale_ratio"] < 0.8
    assert r["network_unrotated_unsqueezed"]["within_10deg_5cm"] and r["true_xz_network_y"]["within_10deg_5cm"]


@pytest.mark.slow
def test_the_command_writes_every_figure_and_reuses_its_renders(estimator, tmp_path, monkeypatch, capsys):
    """End to end on tiny env renders (slow: it builds an env and path-traces a few scenes)."""
    import json

    from studies.baselines.diagnose_points import main

    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    checkpoint = str(next(iter(estimator.trained_render_settings)))
    args = ["--checkpoint", checkpoint, "--categories", "mug", "--objects", "2", "--image-size", "160", "120",
            "--spp", "2", "--min-pixels", "20"]
    result = main(args + ["--out", str(tmp_path / "d.json")])
    summary = result["categories"]["mug"]["summary"]
    assert summary["objects"] + summary["skipped"] == 2 and result["estimator"] == "spd_gtdepth"
    for key in ("nocs_mae", "nocs_std_pred", "spread_ratio", "abs_yaw_deg", "handle", "network", "exact_nocs"):
        assert key in summary
    assert result["categories"]["mug"]["render"]["rendered"] >= 1
    assert json.loads((tmp_path / "d.json").read_text())["checkpoint"] == checkpoint
    again = main(args + ["--out", str(tmp_path / "e.json")])
    assert again["categories"]["mug"]["render"]["rendered"] == 0  # read back from the cache
    assert again["categories"]["mug"]["summary"]["exact_nocs"] == summary["exact_nocs"]
    assert "== mug" in capsys.readouterr().out and "exact_nocs" in (tmp_path / "d.md").read_text()
