"""The diagnose and validate commands end to end on tiny renders with an untrained tiny network
(slow: each builds envs and renders a few scenes, minutes on 2 busy cores)."""
from __future__ import annotations

import json

import pytest
import torch

from perception.stereopose import StereoPoseNet, save_checkpoint
from perception.stereopose.solver_types import SolverConfig
from tests.perception.stereopose.conftest import tiny_config

SMALL = ["--image-size", "160", "120", "--spp", "2", "--min-pixels", "20", "--threads", "1"]


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    return save_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny", StereoPoseNet(tiny_config()))


@pytest.mark.slow
def test_diagnose_writes_every_figure_and_reuses_its_renders(tiny_checkpoint, tmp_path, monkeypatch, capsys):
    from studies.stereopose.diagnose import main

    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    args = ["--checkpoint", str(tiny_checkpoint), "--categories", "mug", "--objects", "2", *SMALL]
    result = main(args + ["--out", str(tmp_path / "d.json")])
    summary = result["categories"]["mug"]["summary"]
    assert summary["objects"] + summary["skipped"] == 2
    for key in ("nocs_mae_front", "spread_ratio", "abs_yaw_deg", "handle", "exact_nocs", "rescale_k"):
        assert key in summary
    render = result["categories"]["mug"]["render"]
    assert render["rendered"] >= 1 and render["render_config"]["spp"] == 2
    stored = json.loads((tmp_path / "d.json").read_text())
    assert stored["categories"]["mug"]["summary"]["objects"] == summary["objects"]
    assert "exact_nocs" in (tmp_path / "d.md").read_text()
    again = main(args + ["--out", str(tmp_path / "e.json")])
    assert again["categories"]["mug"]["render"]["rendered"] == 0  # read back from the cache
    assert again["categories"]["mug"]["summary"]["exact_nocs"] == summary["exact_nocs"]
    assert "== mug" in capsys.readouterr().out


@pytest.mark.slow
def test_validate_refuses_the_test_split_and_writes_its_tables(tiny_checkpoint, tmp_path, monkeypatch):
    from studies.stereopose.validate import main

    with pytest.raises(SystemExit):
        main(["--split", "test"])
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    result = main(["--checkpoint", str(tiny_checkpoint), "--categories", "bottle", "--objects", "2",
                   "--grid", "max_rescale=0.25", *SMALL, "--out", str(tmp_path / "v")])
    default = f"max_rescale={SolverConfig().max_rescale}"
    assert set(result["tables"]) == {default, "max_rescale=0.25"}
    assert result["chosen"]["point"] in result["tables"]
    assert (tmp_path / "v" / "validation.md").read_text().startswith("# StereoPose validation")
    assert len(result["records"][default]) == 2


@pytest.mark.slow
def test_diagnose_on_benchmark_like_scenes_measures_only_the_category(tiny_checkpoint, tmp_path, monkeypatch):
    from studies.stereopose.diagnose import main

    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    result = main(["--checkpoint", str(tiny_checkpoint), "--categories", "mug", "--objects", "2", "--split", "train",
                   "--scenes", "mixed", *SMALL, "--out", str(tmp_path / "m.json")])
    assert result["scenes"] == "mixed"
    mug = result["categories"]["mug"]
    assert {r["category"] for r in mug["records"]} == {"mug"}
    assert mug["render"]["source"]["categories"] == ["bottle", "cup", "mug"]
    measured = [r for r in mug["records"] if "skipped" not in r]
    assert all(0.0 <= r["other_glass_fraction"] <= 1.0 and "groups" in r for r in measured)
    assert set(mug["summary"]["groups"]) == {"pose", "occlusion", "crop_content", "context"}
