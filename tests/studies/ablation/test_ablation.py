"""The ablation study: its rows, its resumable training of what is missing, its paired table."""
import json
from pathlib import Path

import numpy as np
import pytest

from eval.pose_errors import evaluate
from eval.records import make_record
from studies.ablation import training, variants
from studies.ablation.table import COLUMNS, ablation_table, write_table
from studies.ablation.variants import ROWS, Variant, plan
from tests.perception.stereopose.conftest import TINY
from tests.perception.stereopose.synthetic_shards import write_shard_dir


def test_rows_switch_each_idea_as_the_paper_does():
    assert Variant(8, 0).flags == [] and Variant(1, 0).flags == ["--no-back-view", "--no-parallax-attention",
                                                                  "--no-epipolar-loss"]
    assert Variant(2, 0).switches == {"back_view": True, "parallax_attention": False, "epipolar": False}
    assert sorted(map(tuple, ROWS.values())) == sorted({(a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1)})
    assert Variant.parse("row5_seed3") == Variant(5, 3)
    with pytest.raises(ValueError, match="row must be one of 1-8"):
        Variant(9, 0)
    with pytest.raises(ValueError, match="not an ablation variant"):
        Variant.parse("row9_seed0")


def test_the_plan_adds_rows_1_and_8_from_the_spread_seed():
    names = [v.name for v in plan(list(range(1, 9)), 0, 1)]
    assert names[:8] == [f"row{r}_seed0" for r in range(1, 9)] and names[8:] == ["row1_seed1", "row8_seed1"]
    with pytest.raises(ValueError, match="must differ"):
        plan([1, 8], 0, 0)


def test_the_benchmark_finds_a_variant_estimator_by_its_spec():
    spec = Variant(3, 1).estimator_spec
    module, attr = spec.split(":")
    assert module == "studies.ablation.variants" and callable(getattr(variants, attr))
    with pytest.raises(AttributeError):
        variants.row9_seed0  # noqa: B018


def _records(errors: dict[str, list[float]]) -> list[dict]:
    """One mug per object; a variant's rotation error per object (translation 1 cm), its score
    falling with the error."""
    records = []
    eye = np.eye(3)
    for name, rot in errors.items():
        for k, deg in enumerate(rot):
            a = np.radians(deg)
            R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
            gt = {"R": eye, "t": [0.0, 0.0, 0.6], "extents": [0.1, 0.1, 0.1], "handle_visible": True}
            pred = {"R": R, "t": [0.01, 0.0, 0.6], "extents": [0.1, 0.1, 0.1], "score": 1.0 / (1.0 + deg)}
            records.append(make_record(f"s{k // 2}", f"ablation_{name}", "mug", k % 2, gt=gt, pred=pred))
    return records


def test_the_table_is_paired_and_its_intervals_cover_the_estimate(tmp_path):
    rng = np.random.default_rng(0)
    full = rng.uniform(0, 20, 40)
    rows = [Variant(1, 0), Variant(8, 0)]
    table = evaluate(_records({"row1_seed0": list(full + 5), "row8_seed0": list(full)}))
    result = ablation_table(table, rows, n_boot=200)
    assert result["objects"] == 40
    for col in COLUMNS:
        full_cell, row1 = result["rows"]["row8_seed0"][col], result["rows"]["row1_seed0"][col]
        assert full_cell["lo"] <= full_cell["ap"] <= full_cell["hi"] and "diff" not in full_cell
        assert row1["diff"] == pytest.approx(row1["ap"] - full_cell["ap"])
        assert row1["diff_lo"] <= row1["diff"] <= row1["diff_hi"]
    # every object 5 deg worse: row 1 loses at 10deg5cm, and the paired interval says so
    worse = result["rows"]["row1_seed0"]["10deg5cm"]
    assert worse["diff"] < 0 and worse["diff_hi"] < 0
    assert result["rows"]["row1_seed0"]["3D25"]["diff"] == 0  # the boxes are the same
    written = write_table(result, rows, {"steps": 3, "batch_size": 4, "data": "d", "config": "cpu", "threads": 1},
                          tmp_path)
    assert {p.name for p in written} >= {"ablation.json", "ablation.md", "ablation.png", "metrics.json"}
    assert "| row1_seed0 | – | – | – |" in (tmp_path / "ablation.md").read_text()
    assert json.loads((tmp_path / "row8_seed0" / "metrics.json").read_text())["objects"] == 40


@pytest.mark.slow
def test_only_missing_variants_are_trained_and_the_records_are_kept(tmp_path, monkeypatch):
    shard_dir = write_shard_dir(tmp_path / "shards", n_samples=8, per_shard=4, crop_size=32)
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    budget = training.Budget(data=str(shard_dir), steps=2, batch_size=4, overrides=tuple(TINY))
    out = tmp_path / "out"
    calls = []
    real = training.subprocess.run
    monkeypatch.setattr(training.subprocess, "run", lambda cmd, **kw: calls.append(cmd) or real(cmd, **kw))
    runs = training.train_missing(budget, [Variant(1, 0), Variant(8, 0)], out, parallel=2)
    by_variant = {Path(cmd[cmd.index("--out") + 1]).name: cmd for cmd in calls}  # the two run in parallel
    assert len(calls) == 2 and "--no-back-view" in by_variant["row1_seed0"] and "--no-back-view" not in by_variant["row8_seed0"]
    for name in ("row1_seed0", "row8_seed0"):
        record = json.loads((out / name / "train.json").read_text())
        assert record["finished"] and record["steps"] == 2 and (runs[name] / "model.pt").exists()
        assert json.loads((out / name / "budget.json").read_text())["variant"] == name
    config = json.loads((out / "row1_seed0" / "config.json").read_text())
    assert config["model"]["back_view"] is False and config["loss"]["epipolar"] is False
    training.train_missing(budget, [Variant(1, 0), Variant(8, 0), Variant(2, 0)], out, parallel=2)
    assert len(calls) == 3 and "--no-parallax-attention" in calls[2] and "--no-back-view" not in calls[2]
