"""eval.compare: grasp flips and pose differences between two records files."""
import copy
import json

import numpy as np
import pytest

from eval.compare import compare_records, main
from eval.records import RecordWriter, make_record
from physics.transforms import rot_y


def _records(n=6):
    out = []
    for i in range(n):
        gt = {"R": rot_y(0.1 * i), "t": [0.01 * i, 0.0, 0.6], "extents": [0.07, 0.2, 0.07], "handle_visible": False}
        for est in ("a", "b"):
            pred = {"R": rot_y(0.1 * i), "t": [0.01 * i, 0.0, 0.6], "extents": [0.07, 0.2, 0.07], "score": 0.5}
            out.append(make_record(f"s{i // 2}", est, "bottle", i % 2, gt, pred, {"success": i % 3 == 0}, 0.01 * i))
    return out


def test_flips_and_pose_differences_are_counted_per_estimator():
    a = _records()
    b = copy.deepcopy(a)
    for r in b:
        r["latency_s"] = 9.0  # wall clock: never a difference
    b[0]["grasp"]["success"] = not b[0]["grasp"]["success"]      # estimator a, object 0
    b[2]["pred"]["t"] = list(np.add(b[2]["pred"]["t"], [0.002, 0, 0]))  # a: 2 mm
    b[4]["pred"]["R"] = (np.asarray(b[4]["pred"]["R"]) @ rot_y(np.radians(3))).tolist()  # a: 3 degrees
    b[5]["pred"] = None                                           # estimator b: a miss in B only
    diff = compare_records(a, b)
    assert diff["matched"] == 12 and diff["only_a"] == diff["only_b"] == 0
    ea, eb = diff["estimators"]["a"], diff["estimators"]["b"]
    assert ea["differing"] == 3 and ea["grasp_flips"] == 1 and ea["grasp_trials"] == 6
    assert ea["success_a"] == pytest.approx(2 / 6) and ea["success_b"] == pytest.approx(1 / 6)
    assert ea["translation_mm"]["max"] == pytest.approx(2.0) and ea["translation_mm"]["median"] == 0.0
    assert ea["rotation_deg"]["max"] == pytest.approx(3.0, abs=1e-6) and ea["rotation_deg"]["median"] == 0.0
    assert eb["prediction_flips"] == 1 and eb["differing"] == 1 and eb["grasp_flips"] == 0
    assert eb["translation_mm"]["n"] == 5 and diff["gt_translation_max_m"] == 0.0
    paired = ea["success_b_minus_a"]                               # one success lost in B of 6 trials
    assert paired["diff"] == pytest.approx(-1 / 6) and paired["ci_low"] <= paired["diff"] <= paired["ci_high"] <= 0
    assert paired["mcnemar_p"] == pytest.approx(1.0) and eb["success_b_minus_a"]["diff"] == 0.0


def test_cli_prints_and_writes_json_and_refuses_unrelated_files(tmp_path, capsys):
    a, b = _records(), _records()
    b[1]["grasp"]["success"] = not b[1]["grasp"]["success"]
    for name, records in (("a.jsonl", a), ("b.jsonl", b)):
        with RecordWriter(tmp_path / name) as writer:
            for r in records:
                writer.write(r)
    assert main([str(tmp_path / "a.jsonl"), str(tmp_path / "b.jsonl"), "--out", str(tmp_path / "diff.json")]) == 0
    printed = capsys.readouterr().out
    assert "12 records matched" in printed and "1/6" in printed
    saved = json.loads((tmp_path / "diff.json").read_text())
    assert saved["estimators"]["b"]["grasp_flips"] == 1 and saved["a"].endswith("a.jsonl")
    other = [dict(r, scene="elsewhere") for r in a]
    with RecordWriter(tmp_path / "c.jsonl") as writer:
        for r in other:
            writer.write(r)
    assert main([str(tmp_path / "a.jsonl"), str(tmp_path / "c.jsonl")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
    assert main([str(tmp_path / "a.jsonl"), str(tmp_path / "missing.jsonl")]) == 2
