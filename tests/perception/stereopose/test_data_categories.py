"""`data.categories`: a shard dataset restricted to some categories yields only their samples and counts only them."""
import json

import numpy as np
import pytest

from assets import CATEGORIES
from perception.stereopose.config import apply_overrides, get_config
from perception.stereopose.data import ShardDataset
from perception.stereopose.shards import load_shard, read_manifest
from tests.perception.stereopose.conftest import tiny_config
from tests.perception.stereopose.synthetic_shards import write_shard_dir

MUG = CATEGORIES.index("mug")


def _stored_mugs(root) -> list[int]:
    """Scene ids of the mug samples in every shard of `root`, read from the decoded shards."""
    manifest = read_manifest(root)
    scenes = []
    for shard in manifest.shards:
        arrays = load_shard(shard.path, manifest.crop_size)
        scenes += [int(s) for s, c in zip(arrays["scene"], arrays["category"]) if c == MUG]
    return sorted(scenes)


def test_the_override_parses_a_json_list_and_unknown_names_are_refused(shard_dir):
    assert apply_overrides(get_config("cpu"), ['data.categories=["mug"]']).data.categories == ("mug",)
    assert get_config("cpu").data.categories == ()
    with pytest.raises(ValueError, match="expected a list"):
        apply_overrides(get_config("cpu"), ["data.categories=mug"])
    with pytest.raises(ValueError, match="data.categories must be distinct names"):
        ShardDataset(shard_dir, tiny_config('data.categories=["jug"]'))


def test_a_mug_only_dataset_yields_every_mug_once_and_counts_only_mugs(shard_dir):
    mugs = _stored_mugs(shard_dir)
    assert 0 < len(mugs) < 12  # the fixture holds other categories too
    dataset = ShardDataset(shard_dir, tiny_config('data.categories=["mug"]'), seed=0)
    samples = list(dataset)
    assert all(int(s["category"]) == MUG for s in samples)
    assert sorted(int(s["scene"]) for s in samples) == mugs
    assert dataset.manifest.samples == len(mugs)  # the training loop's samples per epoch
    spec = dataset.manifest.spec()
    assert spec["categories"] == ["mug"] and spec["samples"] == len(mugs) and spec["stored_samples"] == 12
    everything = ShardDataset(shard_dir, tiny_config(), seed=0)
    assert everything.manifest.samples == 12 and "stored_samples" not in everything.manifest.spec()


def test_the_filtered_epochs_are_a_function_of_the_epoch_alone(shard_dir):
    config = tiny_config('data.categories=["bottle", "mug"]')
    def epoch(e):
        return [(int(s["scene"]), s["left_uv"].tobytes()) for s in ShardDataset(shard_dir, config, seed=3, augment=True,
                                                                                start_epoch=e)]
    first, second = epoch(1), epoch(1)
    assert first == second and len(first) == ShardDataset(shard_dir, config).manifest.samples
    assert epoch(0) != first  # reshuffled, but the same samples
    assert sorted(s for s, _ in epoch(0)) == sorted(s for s, _ in first)


def test_shards_outside_the_data_directory_and_a_category_with_no_sample(tmp_path):
    shards = write_shard_dir(tmp_path / "shards", n_samples=8, per_shard=4, crop_size=32)
    union = tmp_path / "union"
    union.mkdir()
    manifest = json.loads((shards / "manifest.json").read_text())
    first, second = manifest["shards"]
    manifest["shards"] = [dict(first, file="../shards/" + first["file"]), dict(second, file=str(shards / second["file"]))]
    (union / "manifest.json").write_text(json.dumps(manifest))
    assert sorted(int(s["scene"]) for s in ShardDataset(union, tiny_config('data.categories=["mug"]'))) == \
        _stored_mugs(shards)
    for entry in ("shard-00000.npz", "shard-00001.npz"):  # every sample a bottle
        with np.load(shards / entry) as data:
            arrays = {k: data[k] for k in data.files}
        np.savez_compressed(shards / entry, **{**arrays, "category": np.zeros_like(arrays["category"])})
    with pytest.raises(ValueError, match=r"no samples of data.categories \['mug'\]"):
        ShardDataset(union, tiny_config('data.categories=["mug"]'))
    assert ShardDataset(union, tiny_config('data.categories=["bottle"]')).manifest.samples == 8
