"""The segmenter's training command through the one loop, and the trained model's stereo output."""
import json

import numpy as np
import pytest
import torch

from envs.segmenter.config import SegmenterModelConfig
from envs.segmenter.model import SegmenterNet
from envs.segmenter.segmenter import Segmenter, paint
from perception.segmentation.train import main as train_main
from perception.training.checkpoint import CheckpointError
from tests.perception.segmentation.synthetic import write_synthetic_shards


def test_network_shapes_and_input_check():
    net = SegmenterNet(SegmenterModelConfig(channels=(8, 8, 8, 8)))
    out = net(torch.zeros(2, 3, 48, 64))
    assert out["classes"].shape == (2, 4, 48, 64) and out["boundary"].shape == (2, 1, 48, 64)
    with pytest.raises(ValueError, match="multiples of 16"):
        net(torch.zeros(1, 3, 40, 64))


def test_train_command_writes_a_checkpoint_that_segments_stereo_pairs(tmp_path):
    write_synthetic_shards(tmp_path / "data", scenes=4, h=48, w=64)
    out = tmp_path / "ck"
    record = train_main(["--data", str(tmp_path / "data"), "--val-data", str(tmp_path / "data"), "--out", str(out),
                         "--steps", "3", "--batch-size", "2", "--threads", "1", "--no-progress",
                         "--set", "model.channels=[8,8,8,8]", "--set", "model.input_width=64",
                         "--set", "model.input_height=48", "--set", "data.train_crop=[32,32]",
                         "--set", "train.val_every=3", "--set", "train.val_batches=1"])
    assert record["steps"] == 3 and record["finished"] and record["data"]["format"] == "segmentation-shards-v1"
    assert {"classes", "boundary", "glass_iou"} <= set(record["final_val"])
    assert json.loads((out / "render_settings.json").read_text())["render_settings"]["image_size"] == [64, 48]
    seg = Segmenter.load(out)
    rgb = np.random.default_rng(0).integers(0, 255, (96, 128, 3), dtype=np.uint8)   # 2x the network input
    stereo = seg.segment_stereo(rgb, rgb, np.diag([120.0, 120.0, 1.0]), 0.12)
    assert stereo.instance_mask.shape == (96, 128) and stereo.instance_mask.dtype == np.uint8
    assert stereo.category.shape == (6,) and len(stereo.pairs) == len(stereo.scores) <= 6
    n = len(stereo.pairs)
    assert set(np.unique(stereo.instance_mask)) <= set(range(n + 1)) and (stereo.category[:n] >= 0).all()
    assert (stereo.category[n:] == -1).all()
    with pytest.raises(ValueError, match="differ in shape"):
        seg.segment_stereo(rgb, rgb[:48], np.eye(3), 0.12)


def test_missing_checkpoint_names_the_training_command(tmp_path):
    with pytest.raises(CheckpointError, match="perception.segmentation.train"):
        Segmenter.load(tmp_path / "none")


def test_paint_keeps_earlier_masks_on_overlap():
    a = np.zeros((4, 4), bool)
    a[:2] = True
    b = np.zeros((4, 4), bool)
    b[1:3] = True
    out = paint([a, b], (4, 4))
    assert (out[0] == 1).all() and (out[1] == 1).all() and (out[2] == 2).all() and (out[3] == 0).all()
