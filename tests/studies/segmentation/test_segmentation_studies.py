"""The segmenter studies: evaluation figures, validation grid, refusals."""
import json

import numpy as np
import pytest

from assets import CATEGORIES
from envs.segmenter.config import InstanceConfig
from envs.segmenter.segmenter import Segmenter
from perception.segmentation.train import main as train_main
from studies.segmentation.evaluate import ceiling_view, evaluate
from studies.segmentation.report import finite
from studies.segmentation.validate import main as validate_main, true_mask_association
from studies.segmentation.views import min_pixels_for, shard_scenes, view_truth
from tests.perception.segmentation.synthetic import write_synthetic_shards


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(shard directory, checkpoint directory) of synthetic scenes and a 3-step network."""
    root = tmp_path_factory.mktemp("seg")
    write_synthetic_shards(root / "data", scenes=4, h=48, w=64)
    train_main(["--data", str(root / "data"), "--out", str(root / "ck"), "--steps", "3", "--batch-size", "2",
                "--threads", "1", "--no-progress", "--set", "model.channels=[8,8,8,8]", "--set", "model.input_width=64",
                "--set", "model.input_height=48", "--set", "data.train_crop=[32,32]"])
    return root / "data", root / "ck"


def test_view_truth_flags_small_objects():
    mask = np.zeros((48, 64), np.uint8)
    mask[0:10, 0:10] = 1
    mask[20, 20] = 2
    truth = view_truth(mask, np.array([0, 1, 2, -1]), min_pixels=5)
    assert list(truth.slots) == [1, 2] and list(truth.ignore) == [False, True] and list(truth.categories) == [0, 1]
    assert min_pixels_for((480, 640)) == 100 and min_pixels_for((240, 320)) == 25


def test_true_masks_associate_and_survive_the_resolution_ceiling(tiny):
    data, _ = tiny
    scenes = list(shard_scenes(data))
    assert len(scenes) == 4 and true_mask_association(scenes, InstanceConfig()) == 1.0
    truth = view_truth(scenes[0].left_mask, scenes[0].category, 1)
    ceiling = ceiling_view(truth, (32, 24))
    assert ceiling.pred_masks.shape == truth.masks.shape
    assert (ceiling.pred_masks == truth.masks).mean() > 0.95


def test_evaluate_reports_every_figure(tiny):
    data, ck = tiny
    result = evaluate(Segmenter.load(ck), shard_scenes(data), tuple(CATEGORIES))
    assert result["scenes"] == 4 and result["views"] == 8
    assert set(result["mask_ap"]) == {"all", *CATEGORIES} and result["mask_ap"]["bottle"]["objects"] == 8
    assert result["resolution_ceiling"]["mask_ap"]["all"]["AP50"] == pytest.approx(100.0)
    a = result["association"]
    assert a["objects"] == 8 and a["correct"] + a["wrong"] + a["missed"] == 8 and 0.0 <= result["glass_iou"] <= 1.0
    assert result["ms_per_view"]["segment"] > 0
    json.dumps(finite(result), allow_nan=False)


def test_validate_writes_the_grid_and_refuses_test_scenes(tiny, tmp_path):
    data, ck = tiny
    out = tmp_path / "v.json"
    result = validate_main(["--checkpoint", str(ck), "--data", str(data), "--out", str(out)])
    assert len(result["rows"]) == 27 and json.loads(out.read_text())["association_share_true_masks"] == 1.0
    manifest = json.loads((data / "manifest.json").read_text())
    test_dir = tmp_path / "test"
    test_dir.mkdir()
    for entry in manifest["shards"]:
        (test_dir / entry["file"]).write_bytes((data / entry["file"]).read_bytes())
    (test_dir / "manifest.json").write_text(json.dumps({**manifest, "split": "test"}))
    with pytest.raises(SystemExit) as err:
        validate_main(["--checkpoint", str(ck), "--data", str(test_dir), "--out", str(out)])
    assert err.value.code == 2


def test_quality_goals_and_refusals(tmp_path):
    from studies.segmentation.quality import goal_check, main as quality_main

    ap = {c: {"AP": 75.0, "AP50": 95.0, "AP75": 80.0, "objects": 3} for c in CATEGORIES}
    ap["mug"] = {"AP": 60.0, "AP50": 92.0, "AP75": 50.0, "objects": 2}
    goals = goal_check({"mask_ap": ap, "association": {"share_correct": 0.96}, "ms_per_view": {"segment": 120.0}})
    assert goals["AP_per_category"] == {"target": 70.0, "value": 60.0, "met": False}
    assert goals["AP50_per_category"]["met"] and goals["association_share"]["met"] and not goals["ms_per_view"]["met"]
    for argv in (["--checkpoint", str(tmp_path / "none")], ["--scenes", "0"]):
        with pytest.raises(SystemExit) as err:
            quality_main(argv + ["--out", str(tmp_path / "q.json")])
        assert err.value.code == 2
