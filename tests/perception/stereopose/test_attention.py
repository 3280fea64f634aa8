import torch

from perception.stereopose.attention import (ParallaxAttention, parallax_attention_maps, valid_mask,
                                             warp_with_attention, whiten_rows)


def shifted_pair(disparity: int, b=2, c=32, h=5, w=40, seed=0):
    """Right features = left features shifted left by `disparity` columns (x_r = x_l - d)."""
    g = torch.Generator().manual_seed(seed)
    scene = torch.nn.functional.normalize(torch.randn(b, c, h, w + disparity, generator=g), dim=1)
    left = scene[..., :w]                  # left column x sees scene column x
    right = scene[..., disparity:]         # right column x sees scene column x + d: u_r = u_l - d
    return left.contiguous(), right.contiguous()


def test_whitening_zeroes_the_row_mean_and_unit_std():
    x = torch.randn(2, 4, 3, 10) * 5 + 3
    y = whiten_rows(x)
    assert torch.allclose(y.mean(-1), torch.zeros(2, 4, 3), atol=1e-5)
    assert torch.allclose(y.pow(2).mean(-1), torch.ones(2, 4, 3), atol=1e-3)


def test_attention_peaks_at_the_known_disparity():
    d = 7
    left, right = shifted_pair(d)
    a_r2l, a_l2r = parallax_attention_maps(whiten_rows(left), whiten_rows(right))
    assert a_r2l.shape == (2, 5, 40, 40)
    assert torch.allclose(a_r2l.sum(-1), torch.ones(2, 5, 40), atol=1e-5)
    cols = torch.arange(d, 40)                         # left columns whose match is inside the right view
    assert (a_r2l.argmax(-1)[..., cols] == cols - d).all()
    rcols = torch.arange(0, 40 - d)                    # right columns seen by the left view
    assert (a_l2r.argmax(-1)[..., rcols] == rcols + d).all()


def test_module_with_identity_projections_finds_the_disparity_and_warps():
    d = 5
    left, right = shifted_pair(d, c=16)   # unit-norm features: self-match scores highest
    pam = ParallaxAttention(16, attention_channels=16, normalise=False)   # keep the x4 gain: sharp softmax
    with torch.no_grad():
        for conv in (pam.query, pam.key):
            conv.weight.copy_(torch.eye(16).view(16, 16, 1, 1) * 8.0)
            conv.bias.zero_()
    a_r2l, _ = pam.attention(left, right)
    cols = torch.arange(d, 40)
    assert (a_r2l.argmax(-1)[..., cols] == cols - d).all()
    warped = warp_with_attention(a_r2l, right)
    assert (warped[..., cols] - left[..., cols]).abs().max() < 0.05   # features are ~0.25 in size
    fused_l, fused_r, extras = pam(left, right)
    assert fused_l.shape == left.shape and fused_r.shape == right.shape
    # left columns < d have no match in the right view: they receive little mass from the right
    v_left = extras["valid_left"][0, 0]
    assert v_left[:, d:].mean() > 0.9 and v_left[:, 1:d].mean() < 0.5


def test_hard_valid_mask_thresholds_received_mass():
    a = torch.zeros(1, 1, 3, 3)
    a[0, 0, :, 0] = 1.0                                # all three rows point at column 0
    mask = valid_mask(a, "hard", 0.1)
    assert mask.tolist() == [[[[1.0, 0.0, 0.0]]]]
