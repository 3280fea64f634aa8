"""The ablation study: its rows, its resumable training and per-variant evaluation, its paired (partial) table."""
import gzip
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from eval.pose_errors import evaluate
from eval.records import make_record, read_records
from studies.ablation import __main__ as ablation, training, variants
from studies.ablation.evaluation import EVAL_FILE, RECORDS_FILE, evaluate_variant, evaluation_key, is_evaluated
from studies.ablation.table import COLUMNS, ROTATION, ablation_table, markdown, write_table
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
    rot1, rot8 = result["rows"]["row1_seed0"][ROTATION], result["rows"]["row8_seed0"][ROTATION]
    assert rot8["median"] == pytest.approx(np.median(full), abs=1e-6)
    assert rot1["diff"] == pytest.approx(5.0, abs=1e-6) and rot1["diff_lo"] == pytest.approx(5.0, abs=1e-6)
    assert "diff" not in rot8 and rot8["lo"] <= rot8["median"] <= rot8["hi"]
    written = write_table(result, rows, {"steps": 3, "batch_size": 4, "data": "d", "config": "cpu", "threads": 1},
                          tmp_path)
    assert {p.name for p in written} == {"ablation.json", "ablation.md", "ablation.png"}
    assert "| row1_seed0 | – | – | – |" in (tmp_path / "ablation.md").read_text()
    assert json.loads((tmp_path / "ablation.json").read_text())["partial"] is False


def test_each_idea_alone_is_paired_against_row_1():
    rng = np.random.default_rng(1)
    base = rng.uniform(0, 20, 40)
    rows = [Variant(1, 0), Variant(2, 0), Variant(8, 0)]
    table = evaluate(_records({"row1_seed0": list(base + 5), "row2_seed0": list(base), "row8_seed0": list(base)}))
    result = ablation_table(table, rows, n_boot=200)
    better = result["rows"]["row2_seed0"]
    assert better["10deg5cm"]["diff1"] > 0 and better["10deg5cm"]["diff1_lo"] > 0
    assert better[ROTATION]["diff1"] == pytest.approx(-5.0, abs=1e-6)
    assert "diff1" not in result["rows"]["row1_seed0"]["10deg5cm"] and "diff1" not in result["rows"]["row8_seed0"][ROTATION]
    text = markdown({**result, "missing": []}, rows, {"steps": 3, "batch_size": 4, "data": "d", "config": "cpu", "threads": 1})
    assert "Each idea alone against row 1" in text and "| row2_seed0 | +0.0 [" in text


def test_a_second_seed_is_paired_against_the_same_row_of_the_first_seed():
    rng = np.random.default_rng(2)
    base = rng.uniform(0, 20, 40)
    rows = [Variant(1, 0), Variant(8, 0), Variant(1, 1), Variant(8, 1)]
    table = evaluate(_records({"row1_seed0": list(base + 5), "row8_seed0": list(base),
                               "row1_seed1": list(base + 5), "row8_seed1": list(base + 3)}))
    result = ablation_table(table, rows, n_boot=200)
    again, full_again = result["rows"]["row1_seed1"], result["rows"]["row8_seed1"]
    assert again[ROTATION]["diff_seed"] == pytest.approx(0.0, abs=1e-6) and again["10deg5cm"]["diff_seed"] == 0
    assert full_again[ROTATION]["diff_seed"] == pytest.approx(3.0, abs=1e-6)
    assert full_again[ROTATION]["diff_seed_lo"] == pytest.approx(3.0, abs=1e-6)
    assert again[ROTATION]["diff"] == pytest.approx(2.0, abs=1e-6)  # against row 8 of its own seed
    assert all("diff_seed" not in result["rows"][n]["3D25"] for n in ("row1_seed0", "row8_seed0"))
    text = markdown({**result, "missing": []}, rows, {"steps": 3, "batch_size": 4, "data": "d", "config": "cpu", "threads": 1})
    assert "paired against its first seed" in text and "| row8_seed1 |" in text


def test_a_missed_object_counts_as_the_worst_rotation_error():
    records = _records({"row1_seed0": [1.0, 2.0, 3.0], "row8_seed0": [1.0, 2.0, 3.0]})
    for record in records:
        if record["estimator"] == "ablation_row1_seed0" and record["scene"] == "s1":
            record["pred"] = None  # the third object: no estimate
    result = ablation_table(evaluate(records), [Variant(1, 0), Variant(8, 0)], n_boot=20)
    assert result["rows"]["row8_seed0"][ROTATION]["median"] == pytest.approx(2.0, abs=1e-6)
    assert result["rows"]["row1_seed0"][ROTATION]["median"] == pytest.approx(2.0, abs=1e-6)  # of 1, 2, 180
    assert result["rows"]["row1_seed0"]["3D25"]["ap"] < result["rows"]["row8_seed0"]["3D25"]["ap"]


def test_rows_evaluated_on_other_objects_are_not_paired():
    records = _records({"row1_seed0": [1.0, 2.0, 3.0, 4.0], "row8_seed0": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match="row8_seed0 was evaluated on 3 of the 4 ground-truth objects"):
        ablation_table(evaluate(records), [Variant(1, 0), Variant(8, 0)], n_boot=20)


def test_each_run_trains_on_the_budget_categories():
    cmd = training.command(training.Budget(data="d"), Variant(1, 0), Path("o"), resume=False)
    assert cmd[cmd.index('data.categories=["mug"]') - 1] == "--set"
    assert not any("data.categories" in a for a in training.command(training.Budget(data="d", categories=()),
                                                                     Variant(1, 0), Path("o"), resume=False))
    with pytest.raises(ValueError, match="data.categories must be distinct names"):
        training.Budget(data="d", categories=("jug",))


def test_the_budget_key_names_the_data_by_content_not_path(tmp_path):
    """The same shard directory on another machine (another home) keeps its kept evaluations."""
    here = write_shard_dir(tmp_path / "a" / "shards", n_samples=4, per_shard=4, crop_size=32)
    there = tmp_path / "b" / "shards"
    shutil.copytree(here, there)
    assert training.Budget(data=str(here)).key() == training.Budget(data=str(there)).key()
    assert training.Budget(data=str(here)).key() != training.Budget(data=str(here), steps=10).key()
    more = write_shard_dir(tmp_path / "c" / "shards", n_samples=8, per_shard=4, crop_size=32)
    assert training.Budget(data=str(more)).key() != training.Budget(data=str(here)).key()


def _keep(out: Path, name: str, records: list[dict], key: dict) -> None:
    """What a finished, evaluated variant leaves under OUT/<variant>/ (no weights anywhere)."""
    kept = out / name
    kept.mkdir(parents=True)
    (kept / "train.json").write_text(json.dumps({"finished": True, "steps": 1500}))
    with gzip.open(kept / RECORDS_FILE, "wt") as f:
        f.writelines(json.dumps(r) + "\n" for r in records if r["estimator"] == f"ablation_{name}")
    (kept / EVAL_FILE).write_text(json.dumps({"key": key}))


def test_committed_variants_are_not_trained_again_and_the_table_is_partial(tmp_path, monkeypatch, capsys):
    """Rows 1 and 8 kept with their records and no weights: nothing is trained or evaluated; with the
    other six rows planned the table is of rows 1 and 8, marked partial, naming the rest."""
    shard_dir = write_shard_dir(tmp_path / "shards", n_samples=4, per_shard=4, crop_size=32)
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    key = evaluation_key(training.Budget(data=str(shard_dir)).key(), 40, 0)
    rng = np.random.default_rng(1)
    full = rng.uniform(0, 20, 40)
    records = _records({"row1_seed0": list(full + 5), "row8_seed0": list(full)})
    out = tmp_path / "out"
    for name in ("row1_seed0", "row8_seed0"):
        _keep(out, name, records, key)
    monkeypatch.setattr(training.subprocess, "run", lambda *a, **k: pytest.fail("a kept variant was trained"))
    monkeypatch.setattr(ablation, "evaluate_variant", lambda *a, **k: pytest.fail("a kept variant was evaluated"))
    common = ["--data", str(shard_dir), "--out", str(out), "--objects", "40", "--n-boot", "50"]
    assert ablation.main([*common, "--rows", "1", "8", "--no-spread"]) == 0
    table = json.loads((out / "ablation.json").read_text())
    assert table["partial"] is False and set(table["rows"]) == {"row1_seed0", "row8_seed0"}
    assert table["rows"]["row1_seed0"]["10deg5cm"]["diff"] < 0

    assert ablation.main([*common, "--table-only"]) == 0  # rows 1-8 and the spread seed planned
    table = json.loads((out / "ablation.json").read_text())
    assert table["partial"] is True and set(table["rows"]) == {"row1_seed0", "row8_seed0"}
    assert table["missing"] == [f"row{r}_seed0" for r in range(2, 8)] + ["row1_seed1", "row8_seed1"]
    assert "**Partial**: 8 variant(s) not evaluated yet: row2_seed0" in (out / "ablation.md").read_text()
    # another eval seed (or objects, or budget): the kept evaluations do not count for it
    assert not is_evaluated(out / "row1_seed0", evaluation_key(key["budget"], 40, 1))
    assert not is_evaluated(out / "row1_seed0", evaluation_key(key["budget"], 50, 0))
    capsys.readouterr()
    assert ablation.main([*common, "--eval-seed", "1", "--table-only"]) == 0
    assert "no variant is done yet" in capsys.readouterr().out


def test_data_without_the_training_category_is_refused(tmp_path, capsys):
    shard_dir = write_shard_dir(tmp_path / "shards", n_samples=4, per_shard=4, crop_size=32)
    manifest = json.loads((shard_dir / "manifest.json").read_text())
    (shard_dir / "manifest.json").write_text(json.dumps(dict(manifest, categories=["bottle", "cup"])))
    assert ablation.main(["--data", str(shard_dir), "--out", str(tmp_path / "out")]) == 2
    assert "holds bottle, cup, not mug" in capsys.readouterr().err


@pytest.mark.slow  # two tiny trainings, then each variant's evaluation on two small rendered scenes
def test_each_variant_is_evaluated_when_trained_and_kept_without_its_weights(tmp_path, monkeypatch):
    shard_dir = write_shard_dir(tmp_path / "shards", n_samples=16, per_shard=4, crop_size=32)
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    budget = training.Budget(data=str(shard_dir), steps=2, batch_size=4, overrides=tuple(TINY))
    key = evaluation_key(budget.key(), 3, 0)
    out = tmp_path / "out"
    calls = []
    real = training.Children.run
    def counting_run(self, cmd, **kw):  # count the training commands
        if "perception.stereopose.train" in cmd:
            calls.append(cmd)
        return real(self, cmd, **kw)
    monkeypatch.setattr(training.Children, "run", counting_run)
    small = dict(image_size=(160, 120), spp=2, depth_sensor="heuristic", num_objects=(1, 2), min_visible_pixels=20)
    evaluated = []

    def then(variant, run):
        assert (run / "model.pt").exists() and training.is_finished(out / variant.name)
        evaluated.append(evaluate_variant(variant, run, out / variant.name, key, n_boot=20, **small))
    assert training.train_each(budget, [Variant(1, 0), Variant(8, 0)], out, 2, then) == []
    by_variant = {Path(cmd[cmd.index("--out") + 1]).name: cmd for cmd in calls}  # the two run in parallel
    assert len(calls) == 2 and "--no-back-view" in by_variant["row1_seed0"] and "--no-back-view" not in by_variant["row8_seed0"]
    assert len(evaluated) == 2 and all(m["objects"] >= 3 for m in evaluated)
    for name in ("row1_seed0", "row8_seed0"):
        record = json.loads((out / name / "train.json").read_text())
        assert record["finished"] and record["steps"] == 2 and record["data"]["categories"] == ["mug"]
        assert json.loads((out / name / "budget.json").read_text())["variant"] == name
        assert is_evaluated(out / name, key) and not (out / name / "model.pt").exists()
        records = read_records(out / name / RECORDS_FILE)
        assert {r["estimator"] for r in records} == {f"ablation_{name}"} and all(r["category"] == "mug" for r in records)
        assert json.loads((out / name / "metrics.json").read_text())["objects"] == evaluated[0]["objects"]
    config = json.loads((out / "row1_seed0" / "config.json").read_text())
    assert config["model"]["back_view"] is False and config["loss"]["epipolar"] is False
    assert config["data"]["categories"] == ["mug"]
    # a new machine: no weights, no renders; the kept variants are neither trained nor evaluated
    shutil.rmtree(tmp_path / "cache")
    monkeypatch.setattr(ablation, "evaluate_variant", lambda *a, **k: pytest.fail("a kept variant was evaluated"))
    argv = ["--data", str(shard_dir), "--out", str(out), "--steps", "2", "--batch-size", "4", "--objects", "3",
            "--n-boot", "20", "--rows", "1", "8", "--no-spread", *[a for item in TINY for a in ("--set", item)]]
    assert ablation.main(argv) == 0 and len(calls) == 2
    table = json.loads((out / "ablation.json").read_text())
    assert table["partial"] is False and set(table["rows"]) == {"row1_seed0", "row8_seed0"}


def test_the_short_tables_show_every_row_and_mark_the_missing_ones():
    from studies.ablation.summary import readme_table, results_table
    rng = np.random.default_rng(3)
    base = rng.uniform(0, 20, 30)
    rows = [Variant(1, 0), Variant(8, 0), Variant(1, 1)]
    result = ablation_table(evaluate(_records({"row1_seed0": list(base + 5), "row8_seed0": list(base),
                                               "row1_seed1": list(base + 4)})), rows, n_boot=50)
    readme = readme_table(result).splitlines()
    assert readme[0].startswith("| row (ideas) | 1 (none) | 2 (A) |") and readme[0].endswith("8 (ABC) |")
    assert readme[4].split(" | ")[1:3] == [f"{result['rows']['row1_seed0']['10deg5cm']['ap']:.1f}", "–"]
    assert readme[5] == "| 10°5cm paper | 16.8 | 19.8 | 18.7 | 21.3 | 26.8 | 21.6 | 21.1 | 34.4 |"
    lines = results_table(result).splitlines()
    assert len(lines) == 2 + 8 + 1 and lines[-1].startswith("| 1, seed 1 | – | – | – |")
    assert lines[3].startswith("| 2 | ✓ | – | – | – (93.3) |")
