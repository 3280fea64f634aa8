"""The benchmark per category split, stopping at N objects: records, timings, summary, resume."""
from __future__ import annotations

import json

import pytest
import torch

from eval.bench.config import BenchmarkConfig
from eval.benchmark import main, run
from eval.records import read_records
from perception.stereopose import StereoPoseNet, save_checkpoint
from tests.eval.conftest import SMALL, records_content
from tests.perception.stereopose.conftest import tiny_config


@pytest.mark.slow  # ~30 s on 2 busy cores: rendering, scoring and plotting
def test_splits_with_an_object_count_write_timed_records_and_a_summary(tmp_path):
    torch.manual_seed(0)
    checkpoint = save_checkpoint(tmp_path / "tiny", StereoPoseNet(tiny_config()))
    out = tmp_path / "eval"
    argv = ["--splits", "mug", "--objects", "2", "--out", str(out), "--no-grasp",
            "--estimators", "stereopose", "stereopose_umeyama", "oracle_5mm_5deg", "--image-size", "160", "120",
            "--spp", "2", "--min-pixels", "30", "--sensor", "none", "--qualitative", "0"]
    for spec in ("stereopose", "stereopose_umeyama"):
        argv += ["--estimator-arg", f"{spec}.checkpoint={checkpoint}", "--estimator-arg", f"{spec}.device=cpu"]
    assert main(argv) == 0
    records = read_records(out / "mug" / "records.jsonl")
    per_estimator = {n: [r for r in records if r["estimator"] == n] for n in {r["estimator"] for r in records}}
    assert set(per_estimator) == {"stereopose", "stereopose_umeyama", "oracle_5mm_5deg"}
    assert len({len(v) for v in per_estimator.values()}) == 1 and len(per_estimator["stereopose"]) >= 2
    for r in per_estimator["stereopose"]:
        assert r["category"] == "mug" and r["latency_s"] >= r["solver_s"] >= 0 and r["network_s"] > 0
        assert r["pred"] is not None or r["error"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["masks"] == "gt" and "gt masks" in (out / "summary.md").read_text().splitlines()[0]
    assert summary["splits"]["mug"]["oracle_5mm_5deg"]["10deg5cm"] == 100.0
    assert summary["timings"]["mug"]["stereopose"]["network_ms_per_object"] > 0
    assert (out / "summary.md").read_text().count("| mug |") == 3
    interval = summary["splits"]["mug"]["stereopose"]["ci95"]["3D25"]  # instances and scenes resampled
    assert f"[{interval['low']:.1f}, {interval['high']:.1f}]" in (out / "summary.md").read_text()
    assert json.loads((out / "mug" / "config.json").read_text())["objects"] == 2
    assert main(argv) == 0  # everything done: nothing re-rendered, nothing duplicated
    assert len(read_records(out / "mug" / "records.jsonl")) == len(records)


def test_the_object_count_stops_at_the_same_scene_with_any_number_of_workers(tmp_path):
    config = BenchmarkConfig(estimators=("oracle",), grasp=False, objects=4, **{**SMALL, "scenes": 50})
    one = read_records(run(config, tmp_path / "one", workers=1, progress=False))
    two = read_records(run(config, tmp_path / "two", workers=2, progress=False))
    assert records_content(one) == records_content(two)
    scenes = sorted({r["scene"] for r in one})
    per_scene = [len({r["object"] for r in one if r["scene"] == s}) for s in scenes]
    assert sum(per_scene) >= 4 and sum(per_scene[:-1]) < 4  # the last scene is the one that reached 4


def test_estimators_that_read_ground_truth_depth_get_it(tmp_path):
    config = BenchmarkConfig(estimators=("spd_gtdepth",), categories=("mug",), grasp=False, objects=1,
                             **{**SMALL, "image_size": (160, 120), "depth_sensor": "active_stereo", "scenes": 5,
                                "min_visible_pixels": 30})
    records = read_records(run(config, tmp_path, progress=False))
    assert records and not any("ground-truth depth" in str(r.get("error", "")) for r in records)
