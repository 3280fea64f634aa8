import math

import numpy as np
import pytest
import torch

from perception.stereopose.data import ShardDataset, collate
from tests.perception.stereopose.conftest import tiny_config
from perception.stereopose.geometry import (crop_to_image, epipolar_distance, fundamental_matrix,
                                            rectified_extrinsics, skew)
from perception.stereopose.losses import (StereoPoseLoss, assignment_entropy, chamfer_squared, deformation_size,
                                          epipolar_loss, nocs_l1, squared_distances)

K = torch.tensor([[500.0, 0, 320], [0, 480.0, 240], [0, 0, 1]], dtype=torch.float64)


def project(points, K):
    uvw = points @ K.T
    return uvw[..., :2] / uvw[..., 2:]


def test_fundamental_matrix_holds_for_a_general_pose():
    rng = np.random.default_rng(1)
    angle = 0.2
    R = torch.tensor([[math.cos(angle), 0, math.sin(angle)], [0, 1, 0], [-math.sin(angle), 0, math.cos(angle)]])
    t = torch.tensor([-0.1, 0.02, 0.03], dtype=torch.float64)
    K_r = torch.tensor([[450.0, 0, 300], [0, 460.0, 250], [0, 0, 1]], dtype=torch.float64)
    X_l = torch.tensor(rng.uniform([-0.2, -0.2, 0.8], [0.2, 0.2, 1.5], (50, 3)))
    X_r = X_l @ R.T.double() + t
    F = fundamental_matrix(K[None], K_r[None], R[None].double(), t[None])
    d = epipolar_distance(project(X_l, K)[None], project(X_r, K_r)[None], F)
    assert d.abs().max() < 1e-6
    moved = project(X_r, K_r)[None] + torch.tensor([0.0, 3.0], dtype=torch.float64)
    assert epipolar_distance(project(X_l, K)[None], moved, F).abs().mean() > 1.0
    assert torch.allclose(skew(t[None])[0] @ X_l[0], torch.linalg.cross(t, X_l[0]))


def test_rectified_residual_is_the_row_difference_in_pixels():
    R, t = rectified_extrinsics(torch.tensor([0.12], dtype=torch.float64))
    F = fundamental_matrix(K[None], K[None], R, t)
    p_l = torch.tensor([[[100.0, 200.0], [400.0, 50.0]]], dtype=torch.float64)
    p_r = torch.tensor([[[60.0, 203.5], [10.0, 48.0]]], dtype=torch.float64)
    assert torch.allclose(epipolar_distance(p_l, p_r, F).abs(), torch.tensor([[3.5, 2.0]], dtype=torch.float64))


def consistent_maps(offset_rows: float = 0.0, m: int = 200):
    """Left pixels with injective NOCS; right pixels = left shifted by a disparity (+ row offset)."""
    g = torch.Generator().manual_seed(0)
    p_l = torch.rand(1, m, 2, generator=g) * torch.tensor([200.0, 100.0]) + torch.tensor([200.0, 150.0])
    nocs = torch.cat([(p_l - p_l.min(1, keepdim=True).values) / 200.0, torch.zeros(1, m, 1)], dim=-1)
    p_r = p_l - torch.tensor([40.0, -offset_rows])
    perm = torch.randperm(m, generator=g)
    return nocs, nocs[:, perm], p_l, p_r[:, perm]


def test_epipolar_loss_is_zero_for_consistent_maps_and_grows_with_a_row_offset():
    R, t = rectified_extrinsics(torch.tensor([0.12]))
    F = fundamental_matrix(K[None].float(), K[None].float(), R, t)
    losses = [float(epipolar_loss(*consistent_maps(dv), F, temperature=1e-5)) for dv in (0.0, 2.0, 5.0, 10.0)]
    assert losses[0] < 1e-2
    assert losses[1] == pytest.approx(2.0, abs=0.1) and losses[3] == pytest.approx(10.0, abs=0.2)
    assert losses == sorted(losses)


def test_epipolar_loss_is_differentiable_in_both_nocs_maps():
    R, t = rectified_extrinsics(torch.tensor([0.12]))
    F = fundamental_matrix(K[None].float(), K[None].float(), R, t)
    m_l, m_r, p_l, p_r = consistent_maps(3.0)
    m_l = (m_l + 0.01 * torch.randn_like(m_l)).requires_grad_()
    m_r = m_r.clone().requires_grad_()
    epipolar_loss(m_l, m_r, p_l, p_r, F, temperature=1e-3).sum().backward()
    assert m_l.grad.abs().sum() > 0 and m_r.grad.abs().sum() > 0


def test_ground_truth_of_the_fixture_is_epipolar_consistent(shard_dir):
    tiny = tiny_config("model.n_sample_points=256")   # dense enough that true matches exist
    batch = collate(list(ShardDataset(shard_dir, tiny, seed=0)))
    targets = {f"{v}_{s}": batch[f"{v}_{s}"] for v in ("left", "right") for s in ("front", "back")}
    loss = StereoPoseLoss(tiny.loss, tiny.model.crop_size)
    residual = float(loss.epipolar(targets, batch))
    crop_pixel = float((batch["crop_left"][:, 2] / tiny.model.crop_size).mean())   # full-image px per crop px
    assert residual < 0.5 * crop_pixel
    shifted = dict(batch, crop_right=batch["crop_right"] + torch.tensor([0.0, 4.0 * crop_pixel, 0.0]))
    assert float(loss.epipolar(targets, shifted)) > 3.0 * crop_pixel
    pix = crop_to_image(batch["left_uv"], batch["crop_left"], tiny.model.crop_size)
    assert (pix[..., 0] > 0).all() and (pix[..., 0] < 320).all()


def test_chamfer_nocs_entropy_and_deformation_terms():
    a = torch.rand(2, 50, 3)
    assert torch.allclose(chamfer_squared(a, a), torch.zeros(2), atol=1e-6)
    grid = torch.stack(torch.meshgrid(*[torch.arange(3.0)] * 3, indexing="ij"), -1).view(1, 27, 3)
    assert torch.allclose(chamfer_squared(grid, grid + torch.tensor([0.1, 0, 0])), torch.tensor([0.02]), atol=1e-5)
    assert torch.allclose(squared_distances(a, a[:, :7]), torch.cdist(a, a[:, :7]).pow(2), atol=1e-5)
    assert torch.allclose(nocs_l1(a, a + 0.1), torch.full((2,), 0.3), atol=1e-5)
    assert torch.allclose(nocs_l1(a, a + 0.05, beta=0.1), torch.full((2,), 3 * 0.5 * 0.05 ** 2 / 0.1), atol=1e-6)
    assert torch.allclose(assignment_entropy(torch.zeros(2, 5, 16)), torch.full((2,), math.log(16)), atol=1e-5)
    peaked = torch.full((1, 3, 16), -1e4)
    peaked[..., 0] = 0
    assert assignment_entropy(peaked).abs().max() < 1e-4
    assert torch.allclose(deformation_size(torch.full((1, 4, 3), 0.1)), torch.tensor([0.1 * math.sqrt(3)]))
