"""Grasp calibration as a benchmark mode: summaries of grasp records, and a tiny run."""
import json

from eval.calibration import main, summarise


def _record(category, estimator, success, reason=None, kind="rim"):
    return {"category": category, "estimator": estimator, "gt": {}, "grasp": {"success": success, "reason": reason,
                                                                              "kind": kind}}


def test_summary_counts_successes_reasons_and_wilson_intervals():
    records = [_record("cup", "oracle", True), _record("cup", "oracle", False, "empty_grasp"),
               _record("cup", "oracle", True), _record("cup", "oracle_5mm_5deg", False, "collision_on_approach"),
               {**_record("cup", "oracle", True), "gt": None}]  # spurious predictions do not count
    table = summarise(records)
    cell = table["cup"]["oracle"]
    assert (cell["n"], cell["successes"]) == (3, 2) and cell["reasons"] == {"empty_grasp": 1}
    assert cell["ci_low"] < 2 / 3 < cell["ci_high"]
    assert table["cup"]["oracle_5mm_5deg"]["rate"] == 0.0 and table["cup"]["oracle_5mm_5deg"]["ci_low"] == 0.0


def test_a_tiny_calibration_run_pairs_levels_on_the_same_objects(tmp_path):
    assert main(["--objects", "2", "--categories", "cup", "--estimators", "oracle", "oracle_10mm_10deg",
                 "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "calibration.json").read_text())
    cells = data["results"]["cup"]
    assert set(cells) == {"oracle", "oracle_10mm_10deg"} and cells["oracle"]["n"] == cells["oracle_10mm_10deg"]["n"] >= 2
    assert (tmp_path / "success_vs_noise.png").stat().st_size > 0
    assert (tmp_path / "cup" / "records.jsonl").exists()
