"""A prediction labelled with another category than its object's: a miss of the object's
category and a false positive of the predicted one, under both protocols."""
import numpy as np
import pytest

from eval.records import RecordError, make_record, validate_record
from eval.score import score, split_mislabelled

EXT = {"bottle": [0.07, 0.22, 0.07], "mug": [0.12, 0.10, 0.09]}


def _gt(t, category):
    return {"R": np.eye(3), "t": np.array(t), "extents": EXT[category], "handle_visible": True}


def _exact(gt, score_, category):
    return {"R": gt["R"], "t": gt["t"], "extents": gt["extents"], "score": score_, "category": category}


def _records(bottle_label: str) -> list[dict]:
    """A bottle whose exact pose is labelled `bottle_label` (score 0.9) and a mug predicted exactly (0.5)."""
    bottle, mug = _gt([0.0, 0.0, 0.6], "bottle"), _gt([0.3, 0.0, 0.6], "mug")
    return [make_record("s0", "a", "bottle", 1, bottle, _exact(bottle, 0.9, bottle_label), None, 0.1),
            make_record("s0", "a", "mug", 2, mug, _exact(mug, 0.5, "mug"), None, 0.1)]


@pytest.mark.parametrize("protocol", ["all", "nocs"])
def test_the_wrong_category_is_a_miss_and_a_false_positive(protocol):
    right = score(_records("bottle"), protocol=protocol, intervals=None).metrics["per_category"]
    assert right["bottle"]["a"]["3D50"] == 100.0 and right["mug"]["a"]["3D50"] == 100.0
    wrong = score(_records("mug"), protocol=protocol, intervals=None).metrics["per_category"]
    assert wrong["bottle"]["a"]["3D50"] == 0.0 and wrong["bottle"]["a"]["n_gt"] == 1  # the bottle is missed
    assert wrong["mug"]["a"]["n_pred"] == 2 and 0.0 < wrong["mug"]["a"]["3D50"] < 100.0  # ranked above the true mug


def test_split_keeps_the_ground_truth_row_and_moves_the_prediction():
    scored = split_mislabelled(_records("mug"))
    assert [(r["category"], r["gt"] is not None, r["pred"] is not None) for r in scored] == \
        [("bottle", True, False), ("mug", False, True), ("mug", True, True)]
    assert scored[0]["error"] == "predicted as mug" and scored[1]["mislabelled_object"] == 1
    old = [{**r, "pred": {k: v for k, v in r["pred"].items() if k != "category"}} for r in _records("bottle")]
    assert split_mislabelled(old) == old  # records without pred.category: the record's category


def test_an_unknown_predicted_category_is_a_record_error():
    record = _records("bottle")[0]
    with pytest.raises(RecordError, match="pred.category"):
        validate_record({**record, "pred": {**record["pred"], "category": "teapot"}})
