"""The checkpoint studies' pure parts: the log fit and its extrapolation, the points of a run,
the paired difference, and a promotion that copies only a better candidate."""
import json
import math

import numpy as np
import pytest

from studies.checkpoints.choose import decide, promote
from studies.checkpoints.curve_fit import bootstrap_fit, log_fit, samples_to_reach
from studies.checkpoints.learning_curve import expand
from studies.checkpoints.validation import paired_difference, score_table


def test_the_log_fit_recovers_a_logarithmic_trend_and_inverts_it():
    samples = [1e4, 2e4, 4e4, 8e4]
    fit = log_fit(samples, [10 + 5 * math.log(s) for s in samples])
    assert fit["b"] == pytest.approx(5) and fit["per_doubling"] == pytest.approx(5 * math.log(2))
    assert samples_to_reach(fit, 10 + 5 * math.log(1e6)) == pytest.approx(1e6, rel=1e-6)
    assert samples_to_reach(log_fit(samples, [30, 29, 28, 27]), 57.8) is None   # falling: never reaches it
    assert log_fit([5e4, 5e4], [1, 2]) is None


def test_a_run_expands_to_its_snapshots_then_itself(tmp_path):
    for d in (tmp_path / "run", tmp_path / "run" / "snapshots" / "step-000300", tmp_path / "run" / "snapshots" / "step-000100"):
        d.mkdir(parents=True, exist_ok=True)
        (d / "model.pt").write_bytes(b"x")
    names = [p.name for _, p in expand([f"keypose={tmp_path / 'run'}"], True)]
    assert names == ["step-000100", "step-000300", "run"]
    with pytest.raises(ValueError, match="ESTIMATOR=DIR"):
        expand(["keypose"], True)
    with pytest.raises(ValueError, match="no model.pt"):
        expand([f"keypose={tmp_path}"], False)


def _rows(hits: list[bool], category: str = "mug") -> list[dict]:
    return [{"category": category, "instance": i % 3, "slot": i, "solved": True, "score": 1.0 - i / 100,
             "iou3d": 0.6, "rot_deg": 5.0 if hit else 20.0, "trans_cm": 1.0} for i, hit in enumerate(hits)]


def test_the_paired_difference_is_zero_for_equal_rows_and_positive_for_more_hits():
    base = _rows([True, False] * 20)
    assert paired_difference(base, base, n_boot=50)["ci95"] == [0.0, 0.0]
    better = paired_difference(base, _rows([True] * 40), n_boot=200)
    assert better["difference"] > 40 and better["ci95"][0] > 0
    with pytest.raises(ValueError, match="same objects"):
        paired_difference(base, base[:-1])


def test_the_bootstrap_band_brackets_a_rising_trend_and_refuses_unpaired_points():
    samples = [1e4, 2e4, 4e4]
    points = [_rows([i < n for i in range(40)]) for n in (10, 20, 30)]     # 25, 50, 75 % hits
    band = bootstrap_fit(samples, points, "mug", "10deg5cm", score_table, target=90.0, n_boot=100)
    fit = log_fit(samples, [score_table(p)["mug"]["10deg5cm"] for p in points])
    low, high = band["per_doubling_ci95"]
    assert 0 < low <= fit["per_doubling"] <= high and band["rising_fraction"] == 1.0
    low, high = band["samples_to_target_ci95"]
    assert low <= samples_to_reach(fit, 90.0) <= high
    flat = bootstrap_fit(samples, [points[0]] * 3, "mug", "10deg5cm", score_table, target=90.0, n_boot=20)
    assert flat["per_doubling_ci95"] == pytest.approx([0.0, 0.0], abs=1e-9) and flat["samples_to_target_ci95"] == [None, None]
    assert bootstrap_fit([1e4, 1e4], points[:2], "mug", "10deg5cm", score_table) is None
    with pytest.raises(ValueError, match="same objects"):
        bootstrap_fit(samples, [points[0], points[1][:-1], points[2]], "mug", "10deg5cm", score_table)


def test_only_a_better_candidate_is_promoted(tmp_path):
    shipped, candidate = score_table(_rows([True, False] * 20)), score_table(_rows([True] * 40))
    assert decide(shipped, candidate, {"difference": 1.0, "ci95": [0.5, 2]})["better"]
    assert not decide(candidate, shipped, {"difference": -1.0, "ci95": [-2, -0.5]})["better"]
    (tmp_path / "new").mkdir()
    (tmp_path / "old").mkdir()
    (tmp_path / "new" / "model.pt").write_bytes(b"new")
    (tmp_path / "new" / "train.json").write_text(json.dumps({"steps": 1}))
    (tmp_path / "old" / "model.pt").write_bytes(b"old")
    assert promote(tmp_path / "new", tmp_path / "old") == ["model.pt", "train.json"]
    assert (tmp_path / "old" / "model.pt").read_bytes() == b"new"
