import numpy as np
import pytest
import torch

from assets import CATEGORIES, make_asset
from perception.baselines.keypose.keypoints import (KEYPOINT_NAMES, MAX_KEYPOINTS, category_keypoint_table,
                                            cyclic_orderings, keypoints_of, padded_orderings)
from perception.baselines.keypose.data import keypose_stream
from perception.baselines.keypose.loss import KeyPoseLoss
from perception.baselines.keypose.model import KeyPoseNet, soft_argmax
from perception.baselines.shard_stream import make_loader
from perception.baselines.keypose.stereo_keypoints import triangulate_crops
from tests.perception.baselines.conftest import tiny_keypose_config


def _batch(crop_shards, n=4):
    stream, _ = keypose_stream(crop_shards, tiny_keypose_config())
    return next(iter(make_loader(stream, n)))


def test_keypoints_follow_the_canonical_frame():
    bottle = make_asset("bottle", "train", 1)
    kp = keypoints_of("bottle", "train", 1)
    assert np.allclose(kp[:, [0, 2]], 0) and np.allclose(kp[:, 1], [-bottle.extents[1] / 2, bottle.extents[1] / 2])
    cup = keypoints_of("cup", "train", 1)
    radii = np.hypot(cup[2:, 0], cup[2:, 2])
    assert np.allclose(radii, radii[0]) and 0.3 < radii[0] / make_asset("cup", "train", 1).extents[0] <= 0.5 + 1e-9
    mug_asset, mug = make_asset("mug", "train", 1), keypoints_of("mug", "train", 1)
    assert mug[3, 0] == pytest.approx(mug_asset.extents[0] / 2)            # handle_outer: the box's +x face
    assert mug[2, 1] > mug[3, 1] > mug[4, 1] and mug[0, 0] < 0 < mug[3, 0]  # handle on +x, top above bottom
    for name in CATEGORIES:
        assert keypoints_of(name, "train", 0).shape == (len(KEYPOINT_NAMES[name]), 3)


def test_cup_rim_orderings_are_the_rotations_about_the_axis():
    cup = keypoints_of("cup", "train", 0)
    orders = cyclic_orderings("cup")
    assert len(orders) == 4 and np.array_equal(orders[0], np.arange(6))
    c, s = 0.0, 1.0                                                          # 90 degrees about y
    R_y = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    rotated = cup @ R_y.T
    assert any(np.allclose(rotated, cup[o], atol=1e-12) for o in orders)
    table = padded_orderings()
    assert table.shape == (3, 4, MAX_KEYPOINTS) and np.all(table[0] == np.arange(MAX_KEYPOINTS))
    canonical, extents = category_keypoint_table("train", 2)
    assert canonical.shape == (3, MAX_KEYPOINTS, 3) and np.all(extents > 0)
    assert np.allclose(canonical[0, 2:], 0)                                  # bottles use 2 of the 6 rows


def test_soft_argmax_of_a_peaked_heatmap_is_the_cell_centre():
    logits = torch.full((1, 2, 8, 8), -50.0)
    logits[0, 0, 2, 5] = 50.0
    logits[0, 1, 7, 0] = 50.0
    _, uv, spread = soft_argmax(logits, 4)
    assert torch.allclose(uv[0], torch.tensor([[22.0, 10.0], [2.0, 30.0]])) and spread.max() < 1e-6


def test_sample_targets_triangulate_to_the_posed_keypoints(crop_shards):
    batch = _batch(crop_shards)
    s = tiny_keypose_config().model.crop_size
    points = triangulate_crops(batch["uv"].double(), batch["disparity"].double(), batch["crop_left"].double(),
                               batch["crop_right"].double(), batch["K"].double(), batch["baseline"].double(), s)
    valid = batch["valid"]
    assert torch.allclose(points[valid], batch["points"][valid].double(), atol=1e-4)
    counts = valid.sum(1)
    assert [int(c) for c in counts] == [len(KEYPOINT_NAMES[CATEGORIES[int(k)]]) for k in batch["category"]]


def test_loss_ignores_cyclic_relabelling_but_not_swaps(crop_shards):
    cfg = tiny_keypose_config()
    batch = _batch(crop_shards)
    batch["category"][:] = CATEGORIES.index("cup")          # six keypoints each, consistent 3D targets
    batch["valid"][:] = True
    batch["points"] = triangulate_crops(batch["uv"], batch["disparity"], batch["crop_left"], batch["crop_right"],
                                        batch["K"], batch["baseline"], cfg.model.crop_size, cfg.loss.min_disparity)
    loss = KeyPoseLoss(cfg.loss, cfg.model.crop_size)
    perfect = {"uv": batch["uv"].clone(), "disparity": batch["disparity"].clone(),
               "spread": torch.zeros_like(batch["disparity"])}
    assert float(loss(perfect, batch)["total"]) < 1e-5
    order = torch.tensor([0, 1, 3, 4, 5, 2])
    shifted = {"uv": perfect["uv"][:, order], "disparity": perfect["disparity"][:, order], "spread": perfect["spread"]}
    assert float(loss(shifted, batch)["total"]) < 1e-5
    swap = torch.tensor([1, 0, 2, 3, 4, 5])
    swapped = {"uv": perfect["uv"][:, swap], "disparity": perfect["disparity"][:, swap], "spread": perfect["spread"]}
    assert float(loss(swapped, batch)["uv"]) > 1e-3


def test_model_shapes_and_a_few_steps_lower_the_loss(crop_shards):
    torch.manual_seed(0)
    cfg = tiny_keypose_config()
    net, loss = KeyPoseNet(cfg.model), KeyPoseLoss(cfg.loss, cfg.model.crop_size)
    batch = _batch(crop_shards)
    out = net(batch["stereo"], batch["category"])
    assert out["uv"].shape == (4, MAX_KEYPOINTS, 2) and out["disparity"].shape == (4, MAX_KEYPOINTS)
    assert out["heatmap"].shape == (4, MAX_KEYPOINTS, 8, 8)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    history = []
    for _ in range(25):
        terms = loss(net(batch["stereo"], batch["category"]), batch)
        history.append(float(terms["total"].detach()))
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
    assert history[-1] < 0.7 * history[0]
    with pytest.raises(ValueError):
        net(batch["stereo"][:, :3], batch["category"])
