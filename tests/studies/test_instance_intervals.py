"""studies.instance_intervals: variance parts of Table I cells and what more instances would buy."""
import json

import numpy as np
import pytest

from eval.records import RecordWriter, make_record
from physics.transforms import rot_y
from studies.instance_intervals import anova_component, main


def test_anova_component_of_balanced_groups():
    hit = np.array([1, 1, 1, 1, 0, 0, 0, 0], float)  # two groups, all between-group
    parts = anova_component(hit, np.array(["a"] * 4 + ["b"] * 4))
    assert parts["within_var"] == 0.0 and parts["icc"] == 1.0
    assert parts["between_var"] == pytest.approx(0.5)  # (MSB 2 - MSW 0) / n0 4
    noise = anova_component(np.array([1, 0, 1, 0, 1, 0, 1, 0], float), np.array(["a"] * 4 + ["b"] * 4))
    assert noise["between_var"] == 0.0 and noise["icc"] == 0.0


def _write_split(directory, instance_effect: bool, rng):
    """A bottle split: 400 objects of 10 instances in 200 scenes; with `instance_effect` the hits
    depend only on the instance (half of them always right, half always wrong)."""
    directory.mkdir(parents=True)
    R = rot_y(0.3)
    with RecordWriter(directory / "records.jsonl") as writer:
        for k in range(400):
            inst = int(rng.integers(0, 10))
            good = inst < 5 if instance_effect else rng.random() < 0.5
            gt = {"R": R, "t": [0.0, 0.0, 0.6], "extents": [0.07, 0.2, 0.07], "handle_visible": False}
            pred = {"R": R, "t": [0.0, 0.0, 0.6 + (0.0 if good else 0.2)], "extents": [0.07, 0.2, 0.07],
                    "score": float(rng.random())}
            writer.write(make_record(f"test-{k // 2:05d}", "stereopose", "bottle", k % 2, gt, pred, None, 0.1,
                                     instance=f"bottle-test-{inst:03d}"))


@pytest.mark.parametrize("instance_effect", [True, False])
def test_more_instances_narrow_only_where_instances_matter(tmp_path, instance_effect):
    _write_split(tmp_path / "runs" / "bottle", instance_effect, np.random.default_rng(0))
    argv = [str(tmp_path / "runs"), "--estimators", "stereopose", "--n-boot", "300", "--out", str(tmp_path / "out")]
    assert main(argv) == 0
    result = json.loads((tmp_path / "out" / "instance_intervals.json").read_text())
    cell = result["splits"]["bottle"]["estimators"]["stereopose"]["recall_10deg5cm"]
    anova = result["splits"]["bottle"]["anova_10deg5cm"]["stereopose"]["bottle"]
    if instance_effect:
        assert cell["instance_share"] > 0.8 and anova["icc"] > 0.8
        assert cell["half_width_at_instances"]["30"] < 0.7 * cell["half_width_now"]
    else:
        assert cell["instance_share"] < 0.3 and anova["icc"] < 0.05
        assert cell["half_width_at_objects_factor"]["2.0"] < 0.8 * cell["half_width_now"]
    assert (tmp_path / "out" / "instance_intervals.md").read_text().startswith("# 95 % half-widths")


def test_a_directory_without_split_records_is_an_error(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error: ")
