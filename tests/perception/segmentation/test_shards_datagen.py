"""The segmentation shard format and its generator."""
import numpy as np
import pytest

from perception.segmentation.datagen import SegmentationDataConfig, main as datagen_main, scene_seed
from perception.segmentation.shards import load_segmentation_shard, read_segmentation_manifest, write_segmentation_shard
from tests.perception.segmentation.synthetic import write_synthetic_shards


def test_round_trip_and_manifest_checks(tmp_path):
    write_synthetic_shards(tmp_path / "d", scenes=3)
    m = read_segmentation_manifest(tmp_path / "d")
    assert m.samples == 3 and len(m.shards) == 2 and m.spec()["samples"] == 3
    a = load_segmentation_shard(*m.shards[0], m.height, m.width, m.max_objects)
    assert a["left_mask"].shape == (2, 48, 64) and a["category"][1, 1] == 2 and a["K"].dtype == np.float32
    with pytest.raises(ValueError, match="holds 2 scenes"):
        load_segmentation_shard(m.shards[0][0], 5, m.height, m.width, m.max_objects)
    with pytest.raises(ValueError, match="must be"):
        load_segmentation_shard(m.shards[0][0], 2, 24, m.width, m.max_objects)
    with pytest.raises(FileNotFoundError, match="perception.segmentation.datagen"):
        read_segmentation_manifest(tmp_path / "missing")


def test_empty_shard_is_well_formed(tmp_path):
    assert write_segmentation_shard(tmp_path / "s.npz", [], 8, 16, 6) == 0
    assert load_segmentation_shard(tmp_path / "s.npz", 0, 8, 16, 6)["right_rgb"].shape == (0, 8, 16, 3)


def test_scene_seeds_differ_between_streams_and_scenes():
    seeds = {scene_seed(s, i) for s in (0, 1) for i in range(50)}
    assert len(seeds) == 100


def test_default_out_is_under_the_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path))
    out = SegmentationDataConfig(seed=1).default_out()
    assert out.parent == tmp_path / "segmentation_shards" and out.name == "train-s1-320x240-spp4"


def test_bad_options_are_one_line_errors(capsys):
    for argv in (["--scenes", "0"], ["--scenes", "2", "--objects", "3", "2"]):
        with pytest.raises(SystemExit) as err:
            datagen_main(argv + ["--out", "/nonexistent/x"])
        assert err.value.code == 2
    assert "error:" in capsys.readouterr().err


@pytest.mark.slow
def test_renders_env_scenes_and_resumes(tmp_path):
    out = tmp_path / "shards"
    argv = ["--scenes", "2", "--scenes-per-shard", "1", "--size", "64", "48", "--spp", "1", "--out", str(out),
            "--no-progress"]
    datagen_main(argv)
    m = read_segmentation_manifest(out)
    a = load_segmentation_shard(*m.shards[0], 48, 64, 6)
    cats = a["category"][0]
    slots = set(np.unique(a["left_mask"][0])) - {0}
    assert slots and all(cats[s - 1] >= 0 for s in slots) and 1 <= (cats >= 0).sum() <= 4
    assert a["K"][0][0, 0] == pytest.approx(600 * 64 / 640) and a["baseline"][0] > 0
    before = (out / "shard-00000.npz").stat().st_mtime_ns
    (out / "shard-00001.npz").unlink()
    datagen_main(argv)                                   # resumes: only the missing shard is rendered
    assert (out / "shard-00000.npz").stat().st_mtime_ns == before
    again = load_segmentation_shard(out / "shard-00001.npz", 1, 48, 64, 6)
    assert again["scene"][0] == 1
