import numpy as np
import pytest
import torch

from perception.baselines.spd.depth_augment import blobs_covering, corrupt_depth
from perception.baselines.shard_stream import make_loader
from perception.baselines.spd.config import SPDDataConfig, get_spd_config
from perception.baselines.spd.data import spd_stream
from perception.baselines.spd.loss import SPDLoss
from perception.baselines.spd.model import SPDNet
from tests.perception.baselines.conftest import tiny_spd_config


def _batch(crop_shards, augment=False, n=4):
    stream, _ = spd_stream(crop_shards, tiny_spd_config(), augment=augment)
    return next(iter(make_loader(stream, n)))


def test_model_shapes_and_assignment_rows_sum_to_one(crop_shards):
    cfg = tiny_spd_config()
    batch = _batch(crop_shards)
    out = SPDNet(cfg.model)(batch["rgb"], batch["uv"], batch["points"], batch["category"])
    b, n, N = batch["rgb"].shape[0], cfg.model.n_points, cfg.model.n_prior_points
    assert out["nocs"].shape == (b, n, 3) and out["assign"].shape == (b, n, N)
    assert out["reconstruction"].shape == (b, N, 3) and out["deformation"].abs().max() < 0.05
    assert torch.allclose(out["assign"].sum(-1), torch.ones(b, n))
    with pytest.raises(ValueError):
        SPDNet(cfg.model)(batch["rgb"][:, :, :16], batch["uv"], batch["points"], batch["category"])


def test_paper_preset_has_spd_dimensions():
    m = get_spd_config("paper").model
    assert (m.n_points, m.n_prior_points, m.local_dim, m.global_dim, m.head_hidden, m.feature_channels) == \
        (1024, 1024, 64, 1024, (512, 256), 32)


def test_training_samples_are_consistent_with_the_pose(crop_shards):
    """Points back-projected from the exact depth equal s R (nocs - 0.5) + t of their targets."""
    batch = _batch(crop_shards)
    for k in range(batch["rgb"].shape[0]):
        R, t, s = batch["R"][k].double(), batch["t"][k].double(), float(batch["nocs_scale"][k])
        mapped = s * (batch["nocs"][k].double() - 0.5) @ R.T + t
        assert torch.median((mapped - batch["points_camera"][k].double()).norm(dim=1)) < 1e-3
        centred = batch["points"][k].double() * tiny_spd_config().model.point_unit + batch["centre"][k].double()
        assert torch.allclose(centred, batch["points_camera"][k].double(), atol=1e-5)


def test_a_few_steps_lower_the_loss_on_a_tiny_batch(crop_shards):
    torch.manual_seed(0)
    cfg = tiny_spd_config()
    net, loss = SPDNet(cfg.model), SPDLoss(cfg.loss)
    batch = _batch(crop_shards)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    history = []
    for _ in range(40):  # at 25 the loss was 0.70-0.72 of the first, by the scenes' settled layouts
        terms = loss(net.forward_batch(batch), batch)
        history.append({k: float(v.detach()) for k, v in terms.items()})
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
    assert history[-1]["total"] < 0.7 * history[0]["total"]
    assert history[-1]["corr"] < history[0]["corr"]


def test_depth_corruption_touches_only_the_mask_and_makes_holes():
    g = np.random.default_rng(0)
    depth = np.full((32, 32), 0.6, np.float32)
    mask = np.zeros((32, 32), bool)
    mask[8:24, 8:24] = True
    cfg = SPDDataConfig(augment_probability=1.0, hole_fraction=0.5, noise_std=0.004)
    changed_any, holes_any = False, False
    for seed in range(10):
        out = corrupt_depth(depth, mask, np.random.default_rng(seed), cfg)
        assert np.array_equal(out[~mask], depth[~mask])
        changed_any |= bool(np.any(out[mask] != depth[mask]))
        holes_any |= bool(np.any(out[mask] == 0))
    assert changed_any and holes_any
    exact = corrupt_depth(depth, mask, g, SPDDataConfig(augment_probability=0.0))
    assert np.array_equal(exact, depth)
    blobs = blobs_covering(mask, 0.3, np.random.default_rng(1))
    assert not np.any(blobs & ~mask) and blobs.sum() >= 0.3 * mask.sum()


def test_samples_with_too_few_depth_points_are_skipped(crop_shards):
    cfg = tiny_spd_config()
    cfg.data.min_points = 10 ** 6
    stream, _ = spd_stream(crop_shards, cfg)
    assert list(stream) == [] and stream.skipped > 0
