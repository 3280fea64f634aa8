"""The evaluation command end to end on tiny images: records, scores, summary, resume."""
from __future__ import annotations

import json

import pytest
import torch

from eval.records import read_records
from perception.stereopose import StereoPoseNet, save_checkpoint
from perception.stereopose.evaluate import build_estimator, main
from tests.perception.stereopose.conftest import tiny_config


@pytest.mark.slow  # ~25 s on 2 busy cores: rendering, scoring and plotting
def test_evaluate_writes_scored_records_and_resumes(tmp_path):
    torch.manual_seed(0)
    checkpoint = save_checkpoint(tmp_path / "tiny", StereoPoseNet(tiny_config()))
    out = tmp_path / "eval"
    argv = ["--splits", "mug", "--objects", "2", "--out", str(out), "--checkpoint", str(checkpoint),
            "--estimators", "stereopose", "stereopose_umeyama", "oracle_5mm_5deg", "--image-size", "160", "120",
            "--spp", "2", "--min-pixels", "30", "--device", "cpu"]
    summary = main(argv)
    records = read_records(out / "mug" / "records.jsonl")
    names = {r["estimator"] for r in records}
    assert names == {"stereopose", "stereopose_umeyama", "oracle_5mm_5deg"}
    per_estimator = {n: [r for r in records if r["estimator"] == n] for n in names}
    assert len({len(v) for v in per_estimator.values()}) == 1 and len(per_estimator["stereopose"]) >= 2
    for r in per_estimator["stereopose"]:
        assert r["category"] == "mug" and r["latency_s"] >= r["solver_s"] >= 0 and r["network_s"] > 0
        assert r["pred"] is not None or r["error"]
    assert all(r["pred"] is not None for r in per_estimator["oracle_5mm_5deg"])
    assert summary["splits"]["mug"]["oracle_5mm_5deg"]["10deg5cm"] == 100.0
    assert json.loads((out / "mug" / "metrics.json").read_text())["splits"]["mug"]
    assert (out / "summary.md").read_text().count("| mug |") == 3
    main(argv)  # everything done: nothing re-rendered, nothing duplicated
    assert len(read_records(out / "mug" / "records.jsonl")) == len(records)


def test_estimator_names():
    assert build_estimator("oracle_5mm_5deg").name == "oracle_5mm_5deg"
    assert build_estimator("oracle").name == "oracle"


def test_estimators_that_read_ground_truth_depth_get_it():
    from perception.stereopose.evaluate import EvalSettings, SceneEvaluator

    settings = EvalSettings(estimators=("spd_gtdepth",), device="cpu", image_size=(160, 120), spp=2,
                            sensor="active_stereo", min_pixels=30)
    evaluator = SceneEvaluator(settings, "mug")
    _, records, n = evaluator.run(0)
    assert n >= 1 and len(records) == n
    assert not any("ground-truth depth" in str(r.get("error", "")) for r in records)
    evaluator.env.close()
