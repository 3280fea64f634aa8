"""A union of shard directories reads as one training set, and refuses sources that differ."""
import json
from dataclasses import replace

import pytest

from perception.stereopose.config import get_config
from perception.stereopose.crop_samples import DatagenConfig
from perception.stereopose.data import ShardDataset
from perception.stereopose.datagen import generate
from perception.stereopose.shards import read_manifest
from perception.training.shard_union import main, union_manifest, write_union

CONFIG = DatagenConfig(split="train", seed=3, crop_size=32, width=160, height=120, fx=150.0, spp=2,
                       num_objects=(2, 3), min_pixels=40, scenes_per_shard=1, instances=1)


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    root = tmp_path_factory.mktemp("sources")
    generate(CONFIG, scenes=2, out=root / "a")
    generate(replace(CONFIG, seed=4, categories=("mug",), num_objects=(1, 2)), scenes=1, out=root / "b")
    return root


def test_the_union_lists_every_shard_of_its_sources_and_streams_them_all(sources, tmp_path):
    union = tmp_path / "union"
    manifest = write_union([sources / "a", sources / "b"], union)
    parts = [read_manifest(sources / name) for name in ("a", "b")]
    joined = read_manifest(union)
    assert joined.samples == sum(p.samples for p in parts) > 0
    assert [s.path.resolve() for s in joined.shards] == [s.path.resolve() for p in parts for s in p.shards]
    assert [s["path"] for s in manifest["sources"]] == [str(sources / "a"), str(sources / "b")]
    assert manifest["scenes"] == 3 and manifest["generator"]["spp"] == 2
    assert "num_objects" not in manifest["generator"]          # the sources differ there: kept per source
    config = get_config("cpu")
    config.model.crop_size = 32
    streamed = sum(1 for _ in ShardDataset(union, config, shuffle=False, augment=False))
    assert streamed == sum(sum(1 for _ in ShardDataset(sources / n, config, shuffle=False, augment=False))
                           for n in ("a", "b"))
    assert json.loads((union / "manifest.json").read_text())["shards"][0]["file"].startswith("..")


def _fake_source(root, **generator):
    root.mkdir(parents=True)
    (root / "shard-00000.npz").write_bytes(b"")
    raw = {"format": "stereopose-shards-v1", "crop_size": 128, "split": "train", "categories": ["mug"],
           "generator": {"spp": 4, "denoise": True, "width": 640, **generator},
           "shards": [{"file": "shard-00000.npz", "samples": 3, "scenes": [0, 4]}]}
    (root / "manifest.json").write_text(json.dumps(raw))
    return root


def test_sources_rendered_differently_are_refused(tmp_path):
    a, b = _fake_source(tmp_path / "a"), _fake_source(tmp_path / "b", spp=16)
    with pytest.raises(ValueError, match="'spp'"):
        union_manifest([a, b], tmp_path / "u")
    with pytest.raises(ValueError, match="twice"):
        union_manifest([a, a], tmp_path / "u")


def test_the_command_refuses_an_out_with_shards_and_a_missing_source(tmp_path, capsys):
    a = _fake_source(tmp_path / "a")
    assert main([str(a), "--out", str(a)]) == 2 and "holds shard files" in capsys.readouterr().err
    assert main([str(tmp_path / "nowhere"), "--out", str(tmp_path / "u")]) == 2
    assert "no manifest.json" in capsys.readouterr().err and not (tmp_path / "u").exists()
