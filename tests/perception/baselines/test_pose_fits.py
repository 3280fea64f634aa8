"""Pose fits from exact inputs: SPD's RANSAC + Umeyama on exact depth and NOCS, KeyPose's
triangulation + similarity fit on exact keypoints."""
import numpy as np
import pytest
import torch

from assets import CATEGORIES
from perception.baselines.crop_points import backproject, crop_to_full
from perception.baselines.keypose.keypoints import keypoints_of
from perception.baselines.keypose.estimator import fit_keypoints
from perception.baselines.keypose.stereo_keypoints import full_disparity, project_to_crops, triangulate_crops
from perception.similarity import (SimilarityError, extents_from_reconstruction, nocs_pose, ransac_similarity, umeyama,
                                              umeyama_batch)
from perception.stereopose.preprocess import pixels_to_uv
from perception.stereopose.shards import NOCS_DIVISOR, read_manifest


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q * np.linalg.det(q)


def angle_deg(A, B):
    return np.degrees(np.arccos(np.clip((np.trace(A @ B.T) - 1) / 2, -1, 1)))


def samples(root):
    for shard in read_manifest(root).shards:
        with np.load(shard.path) as z:
            for i in range(z["scene"].shape[0]):
                yield {k: z[k][i] for k in z.files}


def test_umeyama_recovers_a_similarity_and_never_returns_a_reflection():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(20, 3))
    R, s, t = random_rotation(rng), 0.37, rng.normal(size=3)
    s_fit, R_fit, t_fit = umeyama(src, s * src @ R.T + t)
    assert s_fit == pytest.approx(s) and np.allclose(R_fit, R) and np.allclose(t_fit, t)
    mirrored = src * np.array([-1.0, 1.0, 1.0])                      # no rotation maps src onto this
    _, R_m, _ = umeyama(src, mirrored)
    assert np.linalg.det(R_m) == pytest.approx(1.0)
    scales, Rs, _ = umeyama_batch(np.stack([src[:5], src[5:10]]), np.stack([src[:5], 2 * src[5:10]]))
    assert np.allclose(scales, [1.0, 2.0]) and np.allclose(Rs, np.eye(3))


def test_ransac_rejects_outliers_and_gives_up_on_noise():
    rng = np.random.default_rng(1)
    q = rng.random((300, 3))
    R, s, t = random_rotation(rng), 0.15, np.array([0.05, -0.02, 0.6])
    p = s * q @ R.T + t
    bad = rng.random(300) < 0.35
    p[bad] += rng.normal(0, 0.05, (bad.sum(), 3))
    fit = ransac_similarity(q, p, np.random.default_rng(2))
    # outliers displaced by less than the threshold (0.1 x NOCS diameter x scale) count as inliers
    assert fit.scale == pytest.approx(s, rel=1e-3) and angle_deg(fit.R, R) < 1.0
    assert not np.any(fit.inliers & (np.linalg.norm(p - (s * q @ R.T + t), axis=1) > 0.045))
    assert fit.inliers[~bad].all()
    with pytest.raises(SimilarityError, match="inlier"):
        ransac_similarity(q, rng.normal(0, 1.0, (300, 3)), np.random.default_rng(3), min_inlier_ratio=0.5)
    with pytest.raises(SimilarityError, match="too few"):
        ransac_similarity(q[:4], p[:4], rng)


def test_spd_fit_from_exact_depth_and_nocs_gives_the_true_pose(crop_shards):
    """Back-projected ground-truth depth of rendered objects with their true NOCS -> true pose."""
    checked = 0
    for sample in samples(crop_shards):
        mask = sample["left_mask"]
        pixels = np.argwhere(mask & (sample["left_depth"] > 0))
        if len(pixels) < 30:
            continue
        S = mask.shape[0]
        uv = crop_to_full(pixels_to_uv(pixels), sample["crop_left"], S)
        points = backproject(uv, sample["left_depth"][pixels[:, 0], pixels[:, 1]], sample["K"])
        nocs = sample["left_front"][pixels[:, 0], pixels[:, 1]].astype(np.float64) / NOCS_DIVISOR
        fit = ransac_similarity(nocs, points, np.random.default_rng(0))
        R, t, s = nocs_pose(fit)
        assert angle_deg(R, sample["R"].astype(float)) < 0.3
        assert np.linalg.norm(t - sample["t"]) < 1e-3
        assert s == pytest.approx(float(sample["nocs_scale"]), rel=3e-3)
        extents = extents_from_reconstruction(sample["model_points"].astype(np.float64), s)
        assert np.allclose(extents, sample["extents"], atol=3e-3)   # model points span the box
        checked += 1
    assert checked >= 3


def test_crop_keypoints_triangulate_back_exactly():
    rng = np.random.default_rng(4)
    K = np.array([[150.0, 0, 79.5], [0, 150.0, 59.5], [0, 0, 1]])
    points = rng.uniform([-0.1, -0.1, 0.4], [0.1, 0.1, 0.9], (6, 3))
    box_l, box_r = np.array([40.3, 20.1, 64.0]), np.array([10.7, 20.1, 64.0])
    uv, d = project_to_crops(points, K, 0.12, box_l, box_r, 32)
    full = full_disparity(d, box_l, box_r, 32)
    assert np.allclose(full, 150.0 * 0.12 / points[:, 2], rtol=1e-5)
    back = triangulate_crops(torch.tensor(uv[None], dtype=torch.float64), torch.tensor(d[None], dtype=torch.float64),
                             torch.tensor(box_l[None]), torch.tensor(box_r[None]), torch.tensor(K[None]),
                             torch.tensor([0.12], dtype=torch.float64), 32)
    assert np.allclose(back[0].numpy(), points, atol=1e-5)


@pytest.mark.parametrize("category", CATEGORIES)
def test_keypose_fit_from_exact_keypoints_gives_the_true_pose(category):
    rng = np.random.default_rng(CATEGORIES.index(category))
    local = keypoints_of(category, "train", 0)
    R, t = random_rotation(rng), np.array([0.02, -0.03, 0.6])
    K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
    box_l, box_r = np.array([250.0, 180.0, 128.0]), np.array([130.0, 180.0, 128.0])
    uv, d = project_to_crops(local @ R.T + t, K, 0.12, box_l, box_r, 128)
    tri = triangulate_crops(*(torch.tensor(x[None], dtype=torch.float64) for x in (uv, d, box_l, box_r, K)),
                            torch.tensor([0.12], dtype=torch.float64), 128)[0].numpy()
    R_fit, t_fit, scale, rms = fit_keypoints(local, tri)
    assert scale == pytest.approx(1.0, abs=1e-5) and rms < 1e-5 and np.allclose(t_fit, t, atol=1e-5)
    if category == "bottle":   # two keypoints fix the axis only (the category is symmetric about it)
        assert np.allclose(R_fit[:, 1], R[:, 1], atol=1e-5)
    else:
        assert angle_deg(R_fit, R) < 1e-3
