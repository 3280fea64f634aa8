"""Calibration pieces: noise parsing, summaries; a one-trial smoke run (slow)."""
import json

import pytest

from grasping.calibrate import main, summarise
from grasping.trials import NoiseLevel, parse_noise


def test_noise_levels_parse_with_units():
    assert parse_noise("0") == NoiseLevel(0.0, 0.0)
    assert parse_noise("5mm/5deg") == NoiseLevel(0.005, 5.0)
    assert parse_noise("1cm/10deg") == NoiseLevel(0.01, 10.0)
    assert parse_noise("0.02m/20deg").label == "20mm/20deg"
    with pytest.raises(ValueError, match="must look like"):
        parse_noise("5deg")


def test_summary_counts_successes_and_reasons():
    noise = [NoiseLevel(0, 0)]
    records = [{"category": "cup", "noise": "0", "success": s, "reason": r, "kind": "rim"}
               for s, r in [(True, None), (False, "empty_grasp"), (True, None)]]
    cell = summarise(records, ["cup"], noise)["cup"]["0"]
    assert (cell["n"], cell["successes"]) == (3, 2) and cell["reasons"] == {"empty_grasp": 1}
    assert cell["ci_low"] < 2 / 3 < cell["ci_high"]


@pytest.mark.slow
def test_one_trial_calibration_writes_json_and_plot(tmp_path):
    summary = main(["--trials", "1", "--categories", "cup", "--noise", "0", "1cm/10deg",
                    "--out", str(tmp_path), "--no-progress"])
    data = json.loads((tmp_path / "calibration.json").read_text())
    assert set(data["results"]["cup"]) == {"0", "10mm/10deg"}
    assert len((tmp_path / "trials.jsonl").read_text().splitlines()) == 2
    assert len(summary["trials"]) == 2 and (tmp_path / "success_vs_noise.png").stat().st_size > 0
    assert summary["results"]["cup"]["0"]["n"] == 1


def test_success_interval_is_scipys_wilson_and_grasping_does_not_import_eval():
    import subprocess
    import sys

    from scipy.stats import binomtest

    from grasping.calibrate import success_interval

    ci = binomtest(7, 9).proportion_ci(confidence_level=0.95, method="wilson")
    assert success_interval(7, 9) == (ci.low, ci.high)
    assert success_interval(0, 12)[0] == 0.0 and success_interval(12, 12)[1] == 1.0
    assert all(x != x for x in success_interval(0, 0))   # NaN without trials
    probe = ("import sys, grasping.calibrate; "
             "print(sorted(m for m in sys.modules if m == 'eval' or m.startswith('eval.')))")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "[]"
