import json
import subprocess
import sys

import numpy as np
import pytest

from eval.records import RecordWriter, jsonable, make_record, read_records
from studies.sample_records import synthesise, write_sample
from eval.score import (
    AP_COLUMNS,
    COLUMNS,
    PROTOCOLS,
    SPLITS,
    evaluate,
    main,
    score_records,
)
from physics.transforms import rot_y

EXT = {"bottle": [0.07, 0.22, 0.07], "mug": [0.12, 0.10, 0.09]}


def rot_x(deg):
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def hand_records():
    """Estimator `a`: bottle 1 exact, bottle 2 missed, a spurious bottle ranked first, the mug
    (handle visible) 7° and 3 cm off. `stereopose`: everything exact, every grasp holds."""
    R0 = rot_y(0.4)
    gt = {o: {"R": R0, "t": np.array([0.1 * o, 0.0, 0.6]), "extents": EXT[c], "handle_visible": c == "mug"}
          for o, c in ((1, "bottle"), (2, "bottle"), (3, "mug"))}
    cats = {1: "bottle", 2: "bottle", 3: "mug"}
    exact = lambda o, s: {"R": gt[o]["R"], "t": gt[o]["t"], "extents": gt[o]["extents"], "score": s}
    recs = [
        make_record("s0", "a", "bottle", 1, gt[1], exact(1, 0.9), {"success": True}, 0.1),
        make_record("s0", "a", "bottle", 2, gt[2], None, None, 0.1),
        make_record("s0", "a", "bottle", "spurious-0", None,
                    {"R": R0, "t": [0.5, 0.2, 0.9], "extents": EXT["bottle"], "score": 0.95}, None, None),
        make_record("s0", "a", "mug", 3, gt[3],
                    {"R": R0 @ rot_x(7), "t": gt[3]["t"] + [0.03, 0, 0], "extents": EXT["mug"], "score": 0.5},
                    {"success": False}, 0.3),
    ]
    recs += [make_record("s0", "stereopose", cats[o], o, gt[o], exact(o, 0.8), {"success": True}, 0.5)
             for o in (1, 2, 3)]
    return recs


def test_recall_is_the_ap_a_perfect_ranking_would_reach():
    m = score_records(hand_records())
    a = m["splits"]
    # bottle: 1 of 2 ground truths within 10 deg / 5 cm (AP 25: the spurious bottle is ranked first)
    assert a["bottle"]["a"]["recall_10deg5cm"] == pytest.approx(50.0) and a["bottle"]["a"]["10deg5cm"] < 50.0
    assert a["mug"]["a"]["recall_10deg5cm"] == pytest.approx(100.0)          # 7 deg, 3 cm
    assert a["all"]["a"]["recall_10deg5cm"] == pytest.approx(75.0)           # per category, then the mean
    assert a["all"]["stereopose"]["recall_10deg5cm"] == pytest.approx(a["all"]["stereopose"]["10deg5cm"])


def test_hand_built_scores():
    m = score_records(hand_records())
    a, ref = m["splits"]["bottle"]["a"], m["splits"]["bottle"]["stereopose"]
    # bottle, ranked: spurious (FP), bottle 1 (TP); 2 ground truths -> AP = (1/2) / 2
    assert all(a[c] == pytest.approx(25.0) for c in AP_COLUMNS)
    assert all(ref[c] == pytest.approx(100.0) for c in AP_COLUMNS)
    assert (a["n_gt"], a["n_pred"], a["rot_err_deg"], a["trans_err_cm"]) == (2, 2, 0.0, 0.0)
    assert m["splits"]["bottle_cup"]["a"] == a           # no cup: the bottle alone
    mug = m["splits"]["mug"]["a"]
    assert mug["rot_err_deg"] == pytest.approx(7.0) and mug["trans_err_cm"] == pytest.approx(3.0)
    expect = {"5deg2cm": 0, "5deg5cm": 0, "10deg2cm": 0, "10deg5cm": 100, "10deg10cm": 100, "3D25": 100}
    assert {c: mug[c] for c in expect} == pytest.approx(expect)
    overall = m["splits"]["all"]["a"]
    assert overall["10deg5cm"] == pytest.approx((25 + 100) / 2)     # mAP over bottle and mug
    assert overall["5deg5cm"] == pytest.approx((25 + 0) / 2)
    assert (overall["n_gt"], overall["n_pred"]) == (3, 3)
    assert overall["rot_err_deg"] == pytest.approx(3.5) and overall["trans_err_cm"] == pytest.approx(1.5)
    assert overall["grasp"]["n"] == 2 and overall["grasp"]["success_rate"] == 0.5
    assert m["splits"]["all"]["stereopose"]["grasp"]["success_rate"] == 1.0
    # paired against the default reference (stereopose): bottle 1 both hold, the mug only stereopose
    p = m["paired"]
    assert p["reference"] == "stereopose"
    r = p["estimators"]["a"]
    assert (r["n"], r["only_reference"], r["only_estimator"], r["p_mcnemar"]) == (2, 1, 0, 1.0)
    assert r["diff"] == pytest.approx(-0.5)
    assert m["latency"]["all"]["a"] == {"n": 3, "mean_s": pytest.approx(0.5 / 3), "median_s": 0.1}


def test_curves_of_hand_built_records():
    from eval.score import score
    curves = score(hand_records()).curves["estimators"]
    exact = curves["stereopose"]["bottle"]
    assert exact["rotation"] == [100.0] * 61 and exact["translation"] == [100.0] * 21
    assert exact["iou3d"][:100] == [100.0] * 100          # IoU 1 up to rounding: the 1.00 step may miss
    mug = curves["a"]["mug"]
    assert mug["rotation"][6] == 0.0 and mug["rotation"][7] == 100.0     # 7° off
    assert mug["translation"][5] == 0.0 and mug["translation"][7] == 100.0  # 3 cm off: 2.5 cm no, 3.5 cm yes
    assert set(curves["a"]) == {"bottle", "mug"}


def test_metrics_schema_is_exact():
    m = json.loads(json.dumps(score_records(hand_records()), allow_nan=False))
    assert set(m) <= {"protocol", "splits", "per_category", "latency", "paired", "intervals"} and m["protocol"] == "all"
    assert set(m["splits"]) == set(SPLITS)
    for split, rows in m["splits"].items():
        assert set(rows) == {"a", "stereopose"}
        for row in rows.values():
            assert set(row) == set(COLUMNS) | {"ci95"}          # grasps recorded everywhere here
            for c in AP_COLUMNS:
                assert isinstance(row[c], float) and 0 <= row[c] <= 100
            for c in ("rot_err_deg", "trans_err_cm"):
                assert isinstance(row[c], float) and row[c] >= 0
            assert isinstance(row["n_gt"], int) and isinstance(row["n_pred"], int)
            assert set(row["grasp"]) == {"n", "success_rate", "ci_low", "ci_high"}
            assert 0 <= row["grasp"]["ci_low"] <= row["grasp"]["success_rate"] <= row["grasp"]["ci_high"] <= 1


def test_absent_categories_and_no_grasps():
    recs = [r for r in hand_records() if r["category"] == "mug"]
    for r in recs:
        r["grasp"] = None
    m = score_records(recs)
    assert set(m["splits"]) == {"mug", "all"}
    assert set(m["per_category"]) == {"mug"}
    assert all("grasp" not in row for row in m["splits"]["mug"].values())
    assert m["splits"]["all"] == m["splits"]["mug"]
    assert m["paired"]["estimators"]["a"]["n"] == 0
    assert score_records([]) == {"protocol": "all", "splits": {}, "per_category": {}, "latency": {}}


def test_only_spurious_predictions_give_null_ap():
    rec = make_record("s", "x", "cup", None, None, {"R": np.eye(3), "t": [0, 0, 1], "extents": [.1, .1, .1],
                                                      "score": 0.5}, None, None)
    row = score_records([rec])["splits"]["all"]["x"]
    assert row["3D25"] is None and row["rot_err_deg"] is None and (row["n_gt"], row["n_pred"]) == (0, 1)


def test_unknown_reference_or_protocol_is_an_error():
    with pytest.raises(ValueError, match="nobody"):
        score_records(hand_records(), reference="nobody")
    with pytest.raises(ValueError, match="unknown protocol 'voc'; expected one of all, nocs"):
        score_records(hand_records(), protocol="voc")


def rodrigues(axis, deg):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.radians(deg)
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_an_error_of_exactly_the_threshold_counts_as_within_it(protocol):
    # a mug with its handle visible (geodesic error), turned by 5° and moved by 2 cm: both errors
    # come out a hair above the threshold in floating point
    gt = {"R": rot_y(0.4), "t": np.array([0.1, 0.0, 0.6]), "extents": EXT["mug"], "handle_visible": True}
    pred = {"R": rodrigues([0.3, 1.0, 0.2], 5.0) @ gt["R"], "t": gt["t"] + [0.02, 0.0, 0.0],
            "extents": EXT["mug"], "score": 0.7}
    table = evaluate([make_record("s", "e", "mug", 1, gt, pred)])
    assert table.rot_err[0] > 5.0 and table.trans_err[0] > 2.0      # rounding, not a real excess
    row = score_records([make_record("s", "e", "mug", 1, gt, pred)], protocol=protocol)["splits"]["mug"]["e"]
    assert row["5deg2cm"] == 100.0 and row["10deg2cm"] == 100.0


def tied_records(seed=5):
    """Synthetic records (several objects per scene) with scores rounded to 0.1: many ties."""
    recs = [jsonable(r) for r in synthesise(40, seed=seed, objects=(2, 4))]
    for r in recs:
        if r["pred"] is not None:
            r["pred"]["score"] = round(r["pred"]["score"], 1)
    return recs


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_shuffled_records_give_identical_metrics(protocol):
    recs = tied_records()
    scores = [r["pred"]["score"] for r in recs if r["pred"] is not None]
    assert len(set(scores)) < len(scores) / 10                      # the test is about ties
    want = score_records(recs, protocol=protocol)
    for seed in range(3):
        shuffled = [recs[i] for i in np.random.default_rng(seed).permutation(len(recs))]
        got = score_records(shuffled, protocol=protocol)
        assert got["splits"] == want["splits"] and got["per_category"] == want["per_category"]


def test_score_command_end_to_end(tmp_path, capsys):
    path = tmp_path / "records.jsonl"
    n = write_sample(path, n_scenes=6, seed=3)
    assert len(read_records(path)) == n
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--reference", "synthetic-precise", "--workers", "1"]) == 0
    text = capsys.readouterr().out
    for title in ("Bottle (bottle)", "Bottle and Cup (bottle_cup)", "Mug (mug)", "All categories (all)"):
        assert title in text
    assert text.index("3D25") < text.index("3D50") < text.index("10°5cm") < text.index("10°10cm") < text.index("3D75")
    assert "synthetic-coarse" in text and "McNemar" in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["splits"]["all"]) == {"synthetic-precise", "synthetic-medium", "synthetic-coarse"}
    assert (out / "table.md").read_text().startswith("# Pose and grasp metrics")
    curves = json.loads((out / "curves.json").read_text())
    assert len(curves["thresholds"]["iou"]) == 101 and len(curves["thresholds"]["degrees"]) == 61
    assert len(curves["thresholds"]["cm"]) == 21
    assert set(curves["estimators"]) == set(metrics["splits"]["all"])
    for per_cat in curves["estimators"].values():
        for c in per_cat.values():
            assert [len(c[k]) for k in ("iou3d", "oiou", "rotation", "translation")] == [101, 101, 61, 21]
    for png in ("curves_synthetic-precise.png", "curves_mean.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Scoring protocol: all" in text and "protocol `all`" in (out / "table.md").read_text()


def test_score_command_nocs_protocol_is_labelled(tmp_path, capsys):
    path = tmp_path / "records.jsonl"
    write_sample(path, n_scenes=6, seed=3)
    out = tmp_path / "nocs"
    assert main([str(path), "--out", str(out), "--protocol", "nocs", "--no-plots", "--workers", "1"]) == 0
    assert "Scoring protocol: nocs" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["protocol"] == "nocs" and json.loads((out / "curves.json").read_text())["protocol"] == "nocs"
    table = (out / "table.md").read_text()
    assert table.startswith("# Pose and grasp metrics (protocol `nocs`)") and "3D IoU > 0.1" in table
    assert not list(out.glob("*.png"))
    assert metrics["splits"] == score_records(read_records(path), protocol="nocs")["splits"]


def test_score_module_runs_and_reports_malformed_files(tmp_path):
    path = tmp_path / "r.jsonl"
    with RecordWriter(path) as w:
        for r in hand_records():
            w.write(r)
    with open(path, "a") as f:
        f.write('{"scene": 1}\n')
    run = subprocess.run([sys.executable, "-m", "eval.score", str(path)], capture_output=True, text=True)
    assert run.returncode == 2
    assert f"{path}, line 8, field 'estimator': missing" in run.stderr


def test_summarize_of_the_runner_scores_under_the_protocol_asked(tmp_path):
    from eval.benchmark import summarize

    path = tmp_path / "records.jsonl"
    write_sample(path, n_scenes=4, seed=1)
    text = summarize(path, tmp_path / "out", protocol="nocs")
    assert "Scoring protocol: nocs" in text
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["protocol"] == "nocs"
