import json

import numpy as np
import pytest
import torch

from perception.stereopose.data import ShardDataset, collate, make_loader
from perception.stereopose.preprocess import nearest_source_index, sample_mask_pixels
from perception.stereopose.shards import load_shard, read_manifest
from tests.perception.stereopose.conftest import tiny_config
from tests.perception.stereopose.synthetic_shards import write_shard_dir


def keys_of(samples):
    return [(int(s["scene"]), float(s["left_uv"][0, 0])) for s in samples]


def test_batches_have_the_shapes_the_model_consumes(shard_dir, tiny):
    batch = next(iter(make_loader(ShardDataset(shard_dir, tiny, seed=0), batch_size=4)))
    m, s = tiny.model.n_sample_points, tiny.model.crop_size
    assert batch["left_rgb"].shape == (4, 3, s, s) and batch["left_rgb"].dtype == torch.float32
    for view in ("left", "right"):
        assert batch[f"{view}_uv"].shape == (4, m, 2)
        for surface in ("front", "back"):
            target = batch[f"{view}_{surface}"]
            assert target.shape == (4, m, 3) and 0 < target.min() and target.max() < 1
    assert batch["model_points"].shape == (4, 1024, 3) and batch["model_points"].dtype == torch.float32
    assert batch["category"].shape == (4,) and batch["category"].dtype == torch.int64
    assert batch["K"].shape == (4, 3, 3) and batch["crop_left"].shape == (4, 3) and batch["baseline"].shape == (4,)


def test_sampled_pixels_lie_in_the_mask_and_targets_match_the_stored_maps(shard_dir):
    """Without the yaw head the targets are the stored maps (with it, mugs are turned: test_yaw)."""
    manifest = read_manifest(shard_dir)
    arrays = load_shard(manifest.shards[0].path, manifest.crop_size)
    sample = next(iter(ShardDataset(shard_dir, tiny_config("model.yaw_head=false"), seed=3, shuffle=False)))
    cols = (sample["right_uv"][:, 0] - 0.5).astype(int)
    rows = (sample["right_uv"][:, 1] - 0.5).astype(int)
    assert arrays["right_mask"][0][rows, cols].all()
    np.testing.assert_allclose(sample["right_back"], arrays["right_back"][0][rows, cols] / 65535.0, rtol=1e-6)


def test_fixed_seed_gives_identical_samples_and_another_seed_differs(shard_dir, tiny):
    first = list(ShardDataset(shard_dir, tiny, seed=7, augment=True))
    again = list(ShardDataset(shard_dir, tiny, seed=7, augment=True))
    other = list(ShardDataset(shard_dir, tiny, seed=8, augment=True))
    assert len(first) == 12 and keys_of(first) == keys_of(again)
    for a, b in zip(first, again):
        assert all(np.array_equal(a[k], b[k]) for k in a)
    assert keys_of(first) != keys_of(other)


def test_epochs_reshuffle_and_repeat_continues(shard_dir, tiny):
    stream = iter(ShardDataset(shard_dir, tiny, seed=0, repeat=True))
    epoch0 = [next(stream) for _ in range(12)]
    epoch1 = [next(stream) for _ in range(12)]
    assert sorted(int(s["scene"]) for s in epoch0) == sorted(int(s["scene"]) for s in epoch1) == list(range(12))
    assert keys_of(epoch0) != keys_of(epoch1)


def test_workers_split_the_shards_without_duplicates(shard_dir, tiny):
    single = list(ShardDataset(shard_dir, tiny, seed=1))
    batches = list(make_loader(ShardDataset(shard_dir, tiny, seed=1), batch_size=2, workers=2))
    scenes = sorted(int(s) for b in batches for s in b["scene"])
    assert scenes == list(range(12))
    by_scene = {int(s["scene"]): s["left_uv"] for s in single}
    for b in batches:   # per-sample pixel draws do not depend on the worker layout
        for scene, uv in zip(b["scene"], b["left_uv"]):
            assert np.array_equal(uv.numpy(), by_scene[int(scene)])


def test_resizing_keeps_pixels_inside_the_mask(tmp_path):
    root = write_shard_dir(tmp_path / "big", n_samples=2, per_shard=2, crop_size=48, seed=5)
    config = tiny_config("model.yaw_head=false")   # 32 px model crops from 48 px stored crops (maps as stored)
    manifest = read_manifest(root)
    arrays = load_shard(manifest.shards[0].path, 48)
    idx = nearest_source_index(48, 32)
    for i, sample in enumerate(ShardDataset(root, config, seed=0, shuffle=False)):
        assert sample["left_rgb"].shape == (3, 32, 32)
        rows = idx[(sample["left_uv"][:, 1] - 0.5).astype(int)]
        cols = idx[(sample["left_uv"][:, 0] - 0.5).astype(int)]
        assert arrays["left_mask"][i][rows, cols].all()
        np.testing.assert_allclose(sample["left_front"], arrays["left_front"][i][rows, cols] / 65535.0, rtol=1e-6)


def test_mask_sampling_uses_replacement_only_when_needed():
    mask = np.zeros((8, 8), bool)
    mask[2, 3] = mask[5, 6] = True
    pix = sample_mask_pixels(mask, 10, np.random.default_rng(0))
    assert pix.shape == (10, 2) and {tuple(p) for p in pix} == {(2, 3), (5, 6)}
    full = np.ones((8, 8), bool)
    assert len({tuple(p) for p in sample_mask_pixels(full, 64, np.random.default_rng(0))}) == 64
    with pytest.raises(ValueError, match="empty mask"):
        sample_mask_pixels(np.zeros((4, 4), bool), 3, np.random.default_rng(0))


def test_tiny_masks_are_skipped_with_a_warning(tmp_path):
    root = write_shard_dir(tmp_path / "d", n_samples=3, per_shard=3, crop_size=32)
    config = tiny_config("data.min_mask_pixels=100000")
    with pytest.warns(UserWarning, match="skipped 3 samples"):
        assert list(ShardDataset(root, config)) == []


def test_bad_shard_directories_raise_clear_errors(tmp_path, tiny):
    with pytest.raises(FileNotFoundError, match="manifest"):
        ShardDataset(tmp_path, tiny)
    root = write_shard_dir(tmp_path / "d", n_samples=2, per_shard=2, crop_size=32)
    manifest = json.loads((root / "manifest.json").read_text())
    (root / "manifest.json").write_text(json.dumps(dict(manifest, format="other")))
    with pytest.raises(ValueError, match="format"):
        ShardDataset(root, tiny)
    (root / "manifest.json").write_text(json.dumps(manifest))
    with np.load(root / "shard-00000.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["left_front"] = arrays["left_front"].astype(np.float32)
    np.savez_compressed(root / "shard-00000.npz", **arrays)
    with pytest.raises(ValueError, match="left_front must be"):
        list(ShardDataset(root, tiny))
    with pytest.raises(ValueError, match="empty"):
        collate([])


def test_more_workers_than_shards_split_the_samples(tmp_path, tiny):
    root = write_shard_dir(tmp_path / "one", n_samples=6, per_shard=6, crop_size=32)
    batches = list(make_loader(ShardDataset(root, tiny, seed=2), batch_size=2, workers=2))
    assert sorted(int(s) for b in batches for s in b["scene"]) == list(range(6))
