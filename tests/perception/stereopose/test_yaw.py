"""View-canonical mugs and the yaw classifier (perception.stereopose.yaw)."""
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from assets import CATEGORIES
from perception.stereopose.data import ShardDataset, make_loader
from perception.stereopose.crop_samples import canonical_yaw
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet
from perception.stereopose.solver_types import PoseSolution
from perception.stereopose.yaw import (bin_centres, canonicalise_sample, decanonicalise, decode_yaw, soft_targets,
                                       yaw_loss)
from perception.training.loop import warm_start
from physics.transforms import rot_y
from tests.perception.stereopose.conftest import tiny_config
from tests.perception.stereopose.synthetic_shards import random_rotation

MUG = CATEGORIES.index("mug")


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.sampled_from([12, 36, 72]))
def test_decoding_the_soft_targets_returns_their_yaw(yaw, bins):
    logits = torch.log(soft_targets(torch.tensor([yaw], dtype=torch.float64), bins, 1.0))[0].numpy()
    decoded, confidence = decode_yaw(logits)
    assert abs((decoded - yaw + math.pi) % (2 * math.pi) - math.pi) < math.radians(1.0)
    assert 0.5 < confidence <= 1.0 + 1e-9


def test_soft_targets_peak_at_the_bin_of_the_yaw_and_sum_to_one():
    yaw = torch.tensor([-3.0, -1.0, 0.2, 3.1])
    targets = soft_targets(yaw, 36, 1.0)
    assert torch.allclose(targets.sum(-1), torch.ones(4))
    centres = bin_centres(36)
    for y, row in zip(yaw.numpy(), targets.numpy()):
        nearest = np.argmin(np.abs((centres - y + np.pi) % (2 * np.pi) - np.pi))
        assert int(np.argmax(row)) == nearest


def test_yaw_loss_is_lower_for_the_right_yaw_and_zero_where_not_valid():
    yaw = torch.tensor([0.5, -2.0])
    right = torch.log(soft_targets(yaw, 36, 1.0))
    wrong = torch.log(soft_targets(yaw + math.pi, 36, 1.0))
    valid = torch.tensor([True, False])
    good, bad = yaw_loss(right, yaw, valid, 1.0), yaw_loss(wrong, yaw, valid, 1.0)
    assert good[0] < bad[0]
    assert good[1] == 0 and bad[1] == 0
    with pytest.raises(ValueError, match="logits"):
        yaw_loss(right[0], yaw, valid, 1.0)


def _mug_sample(rng):
    R = random_rotation(rng)
    t = np.array([0.05, -0.02, 0.6])
    q = rng.uniform(0.1, 0.9, (20, 3))
    q[:3] = 0.0  # no surface there (a back map's misses)
    return {"R": R.astype(np.float32), "t": t.astype(np.float32), "left_front": q.astype(np.float32),
            "model_points": rng.uniform(0, 1, (30, 3)).astype(np.float32)}


def test_canonicalising_a_mug_keeps_every_camera_point_and_turns_z_toward_the_camera():
    rng = np.random.default_rng(3)
    sample = _mug_sample(rng)
    before = {k: np.array(v, np.float64) for k, v in sample.items()}
    canonicalise_sample(sample, ("left_front",))
    assert abs(canonical_yaw(sample["R"].astype(np.float64), before["t"])) < 1e-5
    for key in ("left_front", "model_points"):
        hit = before[key].any(axis=1)
        cam_before = (before[key][hit] - 0.5) @ before["R"].T
        cam_after = (sample[key][hit].astype(np.float64) - 0.5) @ sample["R"].astype(np.float64).T
        assert np.allclose(cam_before, cam_after, atol=1e-5)
    assert np.all(sample["left_front"][:3] == 0)
    assert abs(float(sample["yaw"]) - canonical_yaw(before["R"], before["t"])) < 1e-6


def test_decanonicalise_undoes_the_canonical_turn_and_its_extents():
    rng = np.random.default_rng(5)
    R, t = random_rotation(rng), np.array([0.0, 0.1, 0.7])
    yaw = canonical_yaw(R, t)
    shape = np.array([[0.1, 0.2, 0.4], [0.9, 0.7, 0.6], [0.5, 0.5, 0.5]])  # object frame: wide in x
    shape_canonical = (shape - 0.5) @ rot_y(yaw) + 0.5
    solution = PoseSolution(R @ rot_y(yaw), t, 0.2, np.ones(3), 0.9, {})
    back = decanonicalise(solution, yaw, shape_canonical, "span")
    assert np.allclose(back.R, R, atol=1e-9)
    assert np.allclose(back.extents, 0.2 * (shape.max(0) - shape.min(0)), atol=1e-9)
    assert back.info["yaw_deg"] == pytest.approx(math.degrees(yaw))


def test_the_loader_canonicalises_mugs_only_and_the_loss_trains_the_classifier(shard_dir):
    config = tiny_config("model.yaw_head=true", "model.yaw_bins=12")
    batch = next(iter(make_loader(ShardDataset(shard_dir, config, augment=False), 12)))
    mugs = batch["category"] == MUG
    assert mugs.any() and (~mugs).any()
    assert torch.equal(batch["yaw_valid"], mugs)
    assert torch.all(batch["yaw"][~mugs] == 0)
    for R, t in zip(batch["R"][mugs].double().numpy(), batch["t"][mugs].double().numpy()):
        assert abs(canonical_yaw(R, t)) < 1e-4

    torch.manual_seed(0)
    net = StereoPoseNet(config)
    out = net.forward_batch(batch)
    assert out["yaw_logits"].shape == (12, 12)
    terms = StereoPoseLoss(config.loss, config.model.crop_size)(out, batch)
    assert terms["yaw"] > 0
    terms["total"].backward()
    assert net.yaw[-1].weight.grad.abs().sum() > 0


def test_warm_start_copies_the_fitting_weights_and_names_the_fresh_ones(tmp_path):
    from perception.stereopose.checkpoint import save_checkpoint

    torch.manual_seed(0)
    old = StereoPoseNet(tiny_config("model.yaw_head=false"))
    save_checkpoint(tmp_path, old)
    torch.manual_seed(1)
    new = StereoPoseNet(tiny_config("model.yaw_head=true"))
    report = warm_start(new, tmp_path)
    assert report["fresh"] and all(name.startswith("yaw.") for name in report["fresh"])
    for name, value in old.state_dict().items():
        assert torch.equal(new.state_dict()[name], value)
