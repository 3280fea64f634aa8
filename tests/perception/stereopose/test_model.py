import pytest
import torch

from perception.stereopose.backbone import PSPFeatures, ResNet18
from studies.speed.stereopose_speed import random_batch
from perception.stereopose.config import apply_overrides, get_config
from perception.stereopose.layers import BroadcastConcatLinear, CategorySliceLinear
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet, category_priors, count_parameters
from tests.perception.stereopose.conftest import tiny_config

MAPS = [f"{v}_{s}" for v in ("left", "right") for s in ("front", "back")]


def check_outputs(net, batch):
    m = net.config.model
    out = net.forward_batch(batch)
    b = batch["category"].shape[0]
    for key in MAPS:
        assert out[key].shape == (b, m.n_sample_points, 3)
        assert out[f"assign_{key}"].shape == (b, m.n_sample_points, m.n_prior_points)
        assert torch.allclose(out[f"assign_{key}"].sum(-1), torch.ones(b, m.n_sample_points), atol=1e-4)
    for key in ("deformation", "reconstruction", "prior"):
        assert out[key].shape == (b, m.n_prior_points, 3)
    h = m.crop_size // m.feature_stride
    assert out["attention_r2l"].shape == (b, h, h, h)
    return out


@pytest.mark.parametrize("stride", [8, 16, 32])
def test_resnet_output_stride_and_width(stride):
    net = ResNet18(width=8, output_stride=stride)
    assert net(torch.zeros(1, 3, 64, 64)).shape == (1, 64, 64 // stride, 64 // stride)


def test_psp_features_reach_the_feature_stride():
    net = PSPFeatures(width=8, backbone_stride=32, psp_channels=32, decoder_channels=(16, 16, 16),
                      feature_stride=4, feature_channels=12)
    assert net(torch.zeros(2, 3, 64, 64)).shape == (2, 12, 16, 16)


def test_cpu_config_output_shapes():
    config = get_config("cpu")
    torch.manual_seed(0)
    net = StereoPoseNet(config)
    out = check_outputs(net, random_batch(config, 2, torch.Generator().manual_seed(0)))
    assert out["left_front"].min() >= -0.5 and out["left_front"].max() <= 1.5  # convex combos of P'


def test_paper_config_output_shapes_on_one_sample():
    config = get_config("paper")
    torch.manual_seed(0)
    net = StereoPoseNet(config).eval()
    assert 15e6 < count_parameters(net) < 25e6
    with torch.no_grad():
        check_outputs(net, random_batch(config, 1, torch.Generator().manual_seed(0)))


def test_priors_are_deterministic_subsamples_of_the_shipped_priors():
    a, b = category_priors(64), category_priors(64)
    assert a.shape == (3, 64, 3) and (a == b).all()
    from assets import load_prior
    full = load_prior("mug")
    assert all((full == p).all(1).any() for p in a[2])


def test_deformation_starts_near_zero(tiny):
    net = StereoPoseNet(tiny)
    out = net.forward_batch(random_batch(tiny, 2, torch.Generator().manual_seed(0)))
    assert out["deformation"].abs().max() < 1e-2
    assert torch.equal(out["reconstruction"] - out["deformation"], out["prior"])


def test_split_layers_equal_their_plain_definitions():
    torch.manual_seed(0)
    layer = BroadcastConcatLinear(5, [3, 4], 6)
    x, g1, g2 = torch.randn(2, 7, 5), torch.randn(2, 3), torch.randn(2, 4)
    plain = layer.linear(torch.cat([x, g1[:, None].expand(2, 7, 3), g2[:, None].expand(2, 7, 4)], -1))
    assert torch.allclose(layer(x, [g1, g2]), plain, atol=1e-6)
    head = CategorySliceLinear(5, 3, 4)
    cat = torch.tensor([2, 0])
    full = head.linear(x).view(2, 7, 3, 4)
    assert torch.allclose(head(x, cat), full[torch.arange(2), :, cat], atol=1e-6)
    with pytest.raises(ValueError, match="category"):
        head(x, torch.tensor([3, 0]))


def test_back_view_switch_removes_back_outputs_and_loss_terms():
    config = tiny_config("model.back_view=false")
    net = StereoPoseNet(config)
    batch = random_batch(config, 2, torch.Generator().manual_seed(0))
    out = net.forward_batch(batch)
    assert not any("back" in k for k in out) and "left_front" in out and "right_front" in out
    terms = StereoPoseLoss(config.loss, config.model.crop_size, back_view=False)(out, batch)
    assert not any("back" in k for k in terms) and "nocs_left_front" in terms
    full = StereoPoseNet(tiny_config())
    assert count_parameters(full) > count_parameters(net)


def test_attention_switch_removes_the_fusion_module():
    config = tiny_config("model.parallax_attention=false")
    net = StereoPoseNet(config)
    assert net.attention is None
    out = net.forward_batch(random_batch(config, 2, torch.Generator().manual_seed(0)))
    assert "attention_r2l" not in out and out["right_back"].shape[1] == config.model.n_sample_points
    # without fusion the left assignment does not depend on the right crop (the shared P' still does)
    batch = random_batch(config, 2, torch.Generator().manual_seed(0))
    other = dict(batch, right_rgb=torch.randn_like(batch["right_rgb"]))
    net.eval()
    with torch.no_grad():
        assert torch.equal(net.forward_batch(batch)["assign_left_front"], net.forward_batch(other)["assign_left_front"])
        fused = StereoPoseNet(tiny_config()).eval()
        left_a = fused.features(batch["left_rgb"], batch["right_rgb"])[0]
        left_b = fused.features(other["left_rgb"], other["right_rgb"])[0]
        assert (left_a - left_b).abs().max() > 1e-3


def test_epipolar_switch_keeps_the_metric_but_drops_it_from_the_total(tiny):
    off = apply_overrides(tiny, ["loss.epipolar=false"])
    torch.manual_seed(0)
    net = StereoPoseNet(tiny)
    batch = random_batch(tiny, 2, torch.Generator().manual_seed(0))
    out = net.forward_batch(batch)
    on_terms = StereoPoseLoss(tiny.loss, tiny.model.crop_size)(out, batch)
    off_terms = StereoPoseLoss(off.loss, off.model.crop_size)(out, batch)
    assert torch.allclose(on_terms["total"] - off_terms["total"], 0.01 * on_terms["epipolar"])
    assert not off_terms["epipolar"].requires_grad and on_terms["epipolar"].requires_grad


def test_bad_inputs_are_named():
    config = tiny_config()
    net = StereoPoseNet(config)
    batch = random_batch(config, 2, torch.Generator().manual_seed(0))
    with pytest.raises(ValueError, match="crops"):
        net(batch["left_rgb"][..., :16], batch["right_rgb"], batch["left_uv"], batch["right_uv"], batch["category"])
    with pytest.raises(ValueError, match="left_uv"):
        net(batch["left_rgb"], batch["right_rgb"], batch["left_uv"][0], batch["right_uv"], batch["category"])
