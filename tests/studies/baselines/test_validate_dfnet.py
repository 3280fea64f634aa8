"""The DFNet validation's table from benchmark metrics and its choice."""
from __future__ import annotations

import pytest

from studies.baselines.validate_dfnet import COLUMNS, candidate_table, choose, main


def metrics(value: float, per_estimator: dict | None = None) -> dict:
    per_estimator = per_estimator or {}
    return {"per_category": {c: {e: {k: per_estimator.get(e, value) for k in (*COLUMNS, "3D75")}
                                 for e in ("spd_completed", "sgpa_completed", "keypose")}
                             for c in ("bottle", "cup", "mug")}}


def test_table_mean_covers_the_chosen_estimators_only():
    t = candidate_table(metrics(10.0, {"keypose": 90.0, "sgpa_completed": 30.0}), ["spd_completed", "sgpa_completed"])
    assert set(t) == {"spd_completed", "sgpa_completed", "mean"}
    assert t["spd_completed"]["mug"] == {k: 10.0 for k in COLUMNS}
    assert t["mean"] == pytest.approx(20.0)


def test_choice_takes_the_best_mean_and_keeps_the_first_on_ties():
    est = ["spd_completed"]
    tables = {"0_current": candidate_table(metrics(20.0), est), "1_new": candidate_table(metrics(20.0), est)}
    assert choose(tables) == "0_current"
    tables["2_better"] = candidate_table(metrics(21.0), est)
    assert choose(tables) == "2_better"


def test_a_candidate_without_weights_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--candidates", str(tmp_path)])
    assert f"candidate {tmp_path} has no model.pt" in capsys.readouterr().err
