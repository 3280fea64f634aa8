import numpy as np
import pytest

from assets import CATEGORIES
from eval.depth_metrics import depth_metrics
from perception.baselines.dfnet.datagen import generate
from perception.baselines.dfnet.dataset import prepare_depth_frame
from perception.crops import crop_window
from perception.baselines.dfnet.frames import FrameConfig, downsample_frame, downsampled_intrinsics
from perception.baselines.dfnet.shards import load_depth_shard, read_depth_manifest
from perception.baselines.dfnet.config import DepthDataConfig
from tests.perception.baselines.conftest import FRAME_DATA


def _frames(root):
    m = read_depth_manifest(root)
    for path, n in m.shards:
        arrays = load_depth_shard(path, n, m.height, m.width, m.max_objects)
        for i in range(n):
            yield {k: v[i] for k, v in arrays.items()}


def test_generator_writes_valid_shards(depth_frames):
    m = read_depth_manifest(depth_frames)
    assert (m.width, m.height, m.split, m.samples) == (80, 60, "train", 3)
    assert [e["scenes"] for e in m.raw["shards"]] == [[0, 2], [2, 3]]
    for frame in _frames(depth_frames):
        slots = set(np.unique(frame["instance_mask"])) - {0}
        assert slots and all(frame["category"][s - 1] >= 0 for s in slots)
        assert np.all(frame["category"][len([c for c in frame["category"] if c >= 0]):] == -1)
        objects = frame["instance_mask"] > 0
        assert np.all(frame["gt_depth"][objects] > 0.1)
        assert 0.0 < (frame["raw_depth"] > 0).mean() <= 1.0
        assert frame["rgb"].std() > 1.0


def test_generation_resumes_without_redoing_finished_shards(depth_frames, tmp_path):
    config = FrameConfig(**FRAME_DATA)
    first = depth_frames / "shard-00000.npz"
    stamp = first.stat().st_mtime_ns
    manifest = generate(config, 3, depth_frames, progress=False)
    assert first.stat().st_mtime_ns == stamp and len(manifest["shards"]) == 2
    partial = generate(config, 2, tmp_path, progress=False)      # the first shard again, in a new place
    with np.load(first) as a, np.load(tmp_path / "shard-00000.npz") as b:
        for key in ("rgb", "raw_depth", "gt_depth", "instance_mask", "category"):
            assert np.array_equal(a[key], b[key]), key
    assert partial["scenes"] == 2


def test_downsampling_never_mixes_depths_and_keeps_projection_consistent():
    g = np.random.default_rng(0)
    rgb = g.integers(0, 255, (12, 16, 3), dtype=np.uint8)
    gt = np.where(g.random((12, 16)) > 0.5, 0.5, 0.9).astype(np.float32)
    raw = np.where(g.random((12, 16)) > 0.3, gt, 0.0).astype(np.float32)
    mask = (g.random((12, 16)) > 0.5).astype(np.uint8)
    K = np.array([[20.0, 0, 7.5], [0, 20.0, 5.5], [0, 0, 1]])
    out = downsample_frame(rgb, raw, gt, mask, K, 8, 6)
    values = {np.float32(0.5), np.float32(0.9)}
    assert set(np.unique(out["gt_depth"])) <= values and set(np.unique(out["raw_depth"])) <= values | {np.float32(0)}
    assert out["rgb"].shape == (6, 8, 3) and out["instance_mask"].shape == (6, 8)
    # a point projects to full-res u and to low-res u' with u' = (u + 0.5) / 2 - 0.5
    p = np.array([0.03, -0.02, 0.6])
    uv_full = (K @ p)[:2] / p[2]
    K2 = downsampled_intrinsics(K, 2)
    assert np.allclose((K2 @ p)[:2] / p[2], (uv_full + 0.5) / 2 - 0.5)


def test_flips_and_crops_keep_the_back_projected_points(depth_frames):
    frame = next(_frames(depth_frames))
    arrays = {k: v[None] for k, v in frame.items()}
    plain = prepare_depth_frame(arrays, 0, np.random.default_rng(0), DepthDataConfig(), augment=False)

    def points(sample):
        d, K = sample["gt"][0], sample["K"].astype(np.float64)
        v, u = np.nonzero(d > 0)
        return set(map(tuple, np.round(np.stack([(u - K[0, 2]) / K[0, 0] * d[v, u],
                                                 (v - K[1, 2]) / K[1, 1] * d[v, u], d[v, u]], 1), 5)))

    full = points(plain)
    for seed in range(4):
        cfg = DepthDataConfig(train_crop=(32, 24), flip=True)
        aug = prepare_depth_frame(arrays, 0, np.random.default_rng(seed), cfg, augment=True)
        assert aug["rgb"].shape == (3, 24, 32) and aug["gt"].shape == (1, 24, 32)
        cropped = points(aug)
        mirrored = {(-x, y, z) for x, y, z in cropped}
        assert cropped <= full or mirrored <= {(round(x, 5), y, z) for x, y, z in full}


def test_crop_window_stays_inside_and_refuses_oversized_crops():
    objects = np.zeros((60, 80), bool)
    objects[55, 78] = True
    x0, y0 = crop_window(objects, (32, 24), np.random.default_rng(0), 1.0)
    assert 0 <= x0 <= 48 and 0 <= y0 <= 36 and objects[y0:y0 + 24, x0:x0 + 32].any()
    with pytest.raises(ValueError):
        crop_window(objects, (100, 24), np.random.default_rng(0), 1.0)


def test_table_two_evaluation_matches_the_metrics_module(depth_frames, tiny_checkpoints, tmp_path):
    from perception.baselines.dfnet.completion import DepthCompleter
    from studies.depth_table import evaluate_depth, format_table, main

    result = evaluate_depth(depth_frames, DepthCompleter(tiny_checkpoints["dfnet"], "cpu"), progress=False)
    assert result["frames"] == 3
    raw, gt, mask = [], [], []
    for frame in _frames(depth_frames):
        raw.append(frame["raw_depth"]), gt.append(frame["gt_depth"]), mask.append(frame["instance_mask"] > 0)
    expected = depth_metrics(np.stack(raw), np.stack(gt), np.stack(mask))
    assert result["rows"]["original"]["all"]["rmse"] == pytest.approx(expected["rmse"])
    assert result["rows"]["refined"]["all"]["coverage"] == 1.0
    present = {CATEGORIES[c] for f in _frames(depth_frames) for c in f["category"] if c >= 0}
    assert all(np.isfinite(result["rows"]["original"][c]["mae"]) for c in present)
    assert "original" in format_table(result)
    out = tmp_path / "table2.json"
    main(["--data", str(depth_frames), "--checkpoint", str(tiny_checkpoints["dfnet"]), "--out", str(out),
          "--no-progress", "--device", "cpu"])
    assert out.is_file()
