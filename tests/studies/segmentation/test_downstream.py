"""studies.segmentation.downstream: learned - gt per estimator, paired by object, misses count as failures."""
import json

import numpy as np

from eval.records import make_record
from studies.segmentation import downstream

GT = {"R": np.eye(3), "t": [0.0, 0.0, 0.5], "extents": [0.06, 0.2, 0.06], "handle_visible": False}
NEAR = {"R": np.eye(3), "t": [0.0, 0.0, 0.51], "extents": [0.06, 0.2, 0.06], "score": 0.9}
FAR = {"R": np.eye(3), "t": [0.0, 0.0, 0.7], "extents": [0.06, 0.2, 0.06], "score": 0.5}


def write_run(path, preds, grasps, ap):
    """A run directory: one stereopose record per object, metrics with the given 10deg5cm AP."""
    path.mkdir(parents=True)
    records = [make_record(f"s{i}", "stereopose", "bottle", 1, GT, p, None if g is None else {"success": g})
               for i, (p, g) in enumerate(zip(preds, grasps))]
    (path / "records.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    row = {"3D50": 50.0, "10deg5cm": ap, "10deg10cm": ap}
    (path / "metrics.json").write_text(json.dumps({"splits": {"all": {"stereopose": row}}}))


def test_a_missed_object_is_a_paired_failure_and_the_goal_reads_the_ap_drop(tmp_path):
    write_run(tmp_path / "gt", [NEAR, NEAR, FAR, NEAR], [True, True, False, True], 40.0)
    write_run(tmp_path / "learned", [NEAR, None, FAR, NEAR], [True, False, False, True], 36.0)
    result = downstream.compare(tmp_path / "gt", tmp_path / "learned")
    row = result["run"]["stereopose"]
    assert row["ap"]["10deg5cm"] == {"gt": 40.0, "learned": 36.0, "diff": -4.0}
    assert row["within_10deg5cm"]["n"] == 4 and row["within_10deg5cm"]["gt"] == 75.0
    assert row["within_10deg5cm"]["learned"] == 50.0 and row["within_10deg5cm"]["diff"] == -25.0
    assert row["grasp_success"]["diff"] == -25.0 and row["grasp_success"]["ci95"][1] <= 0.0
    goal = downstream.goals(result)["run"]
    assert goal["10deg5cm_drop"] == 4.0 and not goal["10deg5cm_met"] and not goal["grasp_met"]


def test_runs_of_different_splits_are_refused(tmp_path, capsys):
    write_run(tmp_path / "gt" / "bottle", [NEAR], [None], 1.0)
    write_run(tmp_path / "learned" / "mug", [NEAR], [None], 1.0)
    assert downstream.main(["--gt", str(tmp_path / "gt"), "--learned", str(tmp_path / "learned"),
                            "--out", str(tmp_path / "d")]) == 2
    assert "different splits" in capsys.readouterr().err and not (tmp_path / "d.json").exists()


def test_an_estimate_under_another_category_is_outside(tmp_path):
    write_run(tmp_path / "gt", [NEAR, NEAR], [None, None], 1.0)
    write_run(tmp_path / "learned", [dict(NEAR, category="mug"), NEAR], [None, None], 1.0)
    row = downstream.compare(tmp_path / "gt", tmp_path / "learned")["run"]["stereopose"]
    assert row["within_10deg5cm"]["gt"] == 100.0 and row["within_10deg5cm"]["learned"] == 50.0
