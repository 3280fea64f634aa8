import numpy as np
import pytest
import torch

from perception.baselines.dfnet.loss import DepthCompletionLoss, backproject, surface_normals
from perception.baselines.dfnet.model import DFNet, normalise_depth
from perception.baselines.dfnet.config import DepthLossConfig, DFNetModelConfig, get_dfnet_config
from tests.perception.baselines.conftest import tiny_dfnet_config

K = torch.tensor([[[60.0, 0, 20.0], [0, 60.0, 15.0], [0, 0, 1]]])


def test_presets_have_about_a_million_parameters():
    for name in ("paper", "cpu"):
        n = sum(p.numel() for p in DFNet(get_dfnet_config(name).model).parameters())
        assert 0.8e6 < n < 1.3e6, (name, n)


@pytest.mark.parametrize("size", [(24, 32), (30, 41)])
def test_output_matches_any_input_size_and_stays_in_range_after_clamping(size):
    torch.manual_seed(0)
    net = DFNet(tiny_dfnet_config().model).eval()
    rgb, raw = torch.randn(2, 3, *size), torch.rand(2, 1, *size)
    out = net.complete(rgb, raw)
    assert out.shape == (2, 1, *size)
    assert out.min() >= net.config.depth_min and out.max() <= net.config.depth_max
    with pytest.raises(ValueError):
        net(rgb, raw[:, :, :-1])


def test_missing_depth_maps_to_the_near_end_and_valid_readings_keep_their_order():
    d = torch.tensor([0.0, float("nan"), -1.0, 0.31, 0.8, 5.0])
    n = normalise_depth(d, 0.3, 1.3)
    assert n[0] == 0 and n[1] == 0 and n[2] == 0
    assert 0 < n[3] < n[4] < n[5] and float(n[5]) == pytest.approx(1.0)


def test_normals_of_a_tilted_plane_are_its_normal():
    h, w = 30, 40
    n = torch.tensor([0.3, -0.2, -1.0])
    n = n / n.norm()
    # depth of the plane n . X = -0.5 along each pixel ray (X = z K^-1 (u, v, 1))
    v, u = torch.meshgrid(torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij")
    rays = torch.stack([(u - 20.0) / 60.0, (v - 15.0) / 60.0, torch.ones_like(u)])
    z = -0.5 / torch.einsum("i,ihw->hw", n.double(), rays)
    normals = surface_normals(z[None, None], K.double())
    cos = torch.einsum("i,bihw->bhw", n.double(), normals).abs()
    assert torch.allclose(cos, torch.ones_like(cos), atol=1e-9)
    points = backproject(z[None, None], K.double())
    assert torch.allclose(torch.einsum("i,bihw->bhw", n.double(), points), torch.full((1, h, w), -0.5, dtype=torch.float64))


def test_loss_is_zero_at_the_truth_and_ignores_pixels_without_ground_truth():
    loss = DepthCompletionLoss(DepthLossConfig(), 0.3, 1.3)
    g = torch.Generator().manual_seed(1)
    gt = 0.5 + 0.3 * torch.rand(1, 1, 12, 16, generator=g)
    gt[..., :3, :] = 0.0
    objects = torch.zeros(1, 12, 16, dtype=torch.bool)
    objects[:, 5:9, 6:10] = True
    terms = loss(gt.clone(), gt, objects, K)
    assert float(terms["depth_mse"]) == 0.0 and float(terms["normal"]) < 1e-6
    pred = gt + 0.01
    a = loss(pred, gt, objects, K)
    pred_b = pred.clone()
    pred_b[..., :2, :] = 5.0                                 # rows without ground truth (and not next to it)
    b = loss(pred_b, gt, objects, K)
    assert float(a["total"]) == pytest.approx(float(b["total"]))
    assert float(a["depth_mse"]) == pytest.approx(1e-4, rel=1e-4)
    pred_c = pred.clone()
    pred_c[..., 6, 7] += 0.05                                # an object pixel weighs more than a table pixel
    pred_d = pred.clone()
    pred_d[..., 10, 1] += 0.05
    assert float(loss(pred_c, gt, objects, K)["depth_mse"]) > float(loss(pred_d, gt, objects, K)["depth_mse"])


def test_a_few_steps_lower_the_loss_on_a_tiny_batch():
    torch.manual_seed(0)
    cfg = tiny_dfnet_config()
    net = DFNet(cfg.model)
    loss = DepthCompletionLoss(cfg.loss, cfg.model.depth_min, cfg.model.depth_max)
    g = torch.Generator().manual_seed(0)
    gt = 0.6 + 0.2 * torch.rand(2, 1, 16, 16, generator=g)
    raw = torch.where(torch.rand(2, 1, 16, 16, generator=g) > 0.4, gt, torch.zeros_like(gt))
    rgb, objects = torch.randn(2, 3, 16, 16, generator=g), torch.rand(2, 16, 16, generator=g) > 0.5
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    first = None
    for _ in range(12):
        terms = loss(net(rgb, raw), gt, objects, K.expand(2, 3, 3))
        first = first if first is not None else float(terms["total"].detach())
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
    assert float(terms["total"].detach()) < 0.7 * first


def test_bad_configs_are_refused():
    with pytest.raises(ValueError):
        DFNet(DFNetModelConfig(depth_min=1.0, depth_max=0.5))
    with pytest.raises(ValueError):
        DFNet(DFNetModelConfig(stem_stride=3))
    assert np.isfinite(DFNetModelConfig().depth_max)
