"""Round trip: simulated scenes exported in the TOD layout (`envs.export_tod`) read back as the env
gave them, and the benchmark on them (`--dataset tod:DIR`) gives the direct run's records."""
import json
from pathlib import Path

import numpy as np
import pytest

from envs import export_tod
from envs.transparent_grasp_env import TransparentGraspEnv
from eval import benchmark
from eval.bench.config import BenchmarkConfig, scene_seed
from eval.datasets.tod import TodDataset
from eval.records import read_records
from eval.rotation import rotation_error_deg

SCENE = ["--categories", "mug", "bottle", "--image-size", "160", "120", "--spp", "1", "--no-denoise"]
"""Two tiny one-object scenes (TOD's one object per frame): scene 0 a bottle, scene 1 a mug."""


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tod_sim")
    assert export_tod.main(["--scenes", "2", "--out", str(out), "--num-objects", "1", "1", *SCENE]) == 0
    return out


def test_the_exporters_scenes_are_the_benchmarks():
    config = BenchmarkConfig(seed=3)
    assert [export_tod.scene_seed(3, i) for i in range(4)] == [scene_seed(config, i) for i in range(4)]


def test_exported_frames_read_back_as_the_envs_observation_and_truth(exported):
    dataset = TodDataset(exported)
    env = TransparentGraspEnv(categories=["mug", "bottle"], image_size=[160, 120], spp=1, denoise=False,
                              num_objects=[1, 1])
    categories = set()
    try:
        for i in range(len(dataset)):
            obs, info = dataset.read(i)
            truth = info["objects"][0]
            index = int(truth["source"]["scene"].split("-")[1])
            env_obs, env_info = env.reset(seed=scene_seed(BenchmarkConfig(), index))
            for key in ("left_rgb", "right_rgb", "depth", "instance_mask", "instance_mask_right", "category", "K",
                        "baseline"):
                assert np.array_equal(obs[key], env_obs[key]), key
            np.testing.assert_allclose(obs["T_world_camera"], env_obs["T_world_camera"], atol=1e-12)
            expected = env_info["objects"][0]
            categories.add(expected["category"])
            np.testing.assert_allclose(truth["t"], expected["t"], atol=1e-12)
            np.testing.assert_allclose(truth["extents"], expected["extents"], atol=1e-12)
            np.testing.assert_allclose(truth["R"][:, 1], expected["R"][:, 1], atol=1e-12)  # the axis
            symmetric = expected["category"] != "mug"  # two keypoints leave the roll about y open
            assert rotation_error_deg(truth["R"], expected["R"], symmetric) < 1e-5
            assert (truth["instance"], truth["handle_visible"]) == \
                (expected["instance"].replace("-", "_"), expected["handle_visible"])
    finally:
        env.close()
    assert categories == {"mug", "bottle"}


@pytest.mark.slow
def test_stereopose_gives_the_direct_runs_records_and_the_oracle_scores_100(exported, tmp_path):
    common = ["--estimators", "stereopose", "oracle", "--qualitative", "0", "--no-grasp", *SCENE[:3]]
    assert benchmark.main([*common, "--dataset", f"tod:{exported}", "--out", str(tmp_path / "tod")]) == 0
    assert benchmark.main([*common, *SCENE[3:], "--num-objects", "1", "1", "--scenes", "2",
                           "--out", str(tmp_path / "direct")]) == 0
    sources = {}
    for extra in exported.glob("*/*/000000_extra.json"):
        e = json.loads(extra.read_text())
        sources[str(extra.relative_to(exported)).removesuffix("_extra.json")] = (e["scene"], e["slot"])
    direct = {(r["scene"], r["object"], r["estimator"]): r for r in read_records(tmp_path / "direct/records.jsonl")}
    tod = read_records(tmp_path / "tod/records.jsonl")
    assert len(tod) == len(direct) == 4
    for record in tod:
        twin = direct[sources[record["scene"]] + (record["estimator"],)]
        if record["estimator"] == "stereopose":
            assert record["pred"] == twin["pred"] and record["pred"] is not None
        np.testing.assert_allclose(record["gt"]["t"], twin["gt"]["t"], atol=1e-12)
        assert record["gt"]["handle_visible"] == twin["gt"]["handle_visible"]
    metrics = json.loads((tmp_path / "tod/metrics.json").read_text())["splits"]["all"]
    direct_metrics = json.loads((tmp_path / "direct/metrics.json").read_text())["splits"]["all"]
    for column in ("3D25", "3D50", "10deg5cm", "10deg10cm"):
        assert metrics["oracle"][column] == 100.0
        assert metrics["stereopose"][column] == pytest.approx(direct_metrics["stereopose"][column], abs=1e-6)


@pytest.mark.parametrize("args, message", [(["--scenes", "0"], "--scenes must be >= 1"),
                                           (["--scenes", "1", "--image-size", "0", "0"], "image_size"),
                                           (["--scenes", "1", "--categories", "vase"], "vase")])
def test_bad_export_options_are_one_line_errors(tmp_path, capsys, args, message):
    assert export_tod.main([*args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and not (tmp_path / "out").exists()
