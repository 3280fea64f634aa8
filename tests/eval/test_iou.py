import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import eval.iou as iou_mod
from eval.iou import (
    aabb_iou,
    distinct_symmetry_steps,
    iou_3d,
    iou_oriented,
    oriented_iou,
)
from physics.transforms import rot_y

I3 = np.eye(3)


def nocs_code_iou(R1, t1, e1, R2, t2, e2):
    """The NOCS/SPD/SGPA `asymmetric_3d_iou`, min/max over axis 0 of a 3×8 corner array (the bug)."""
    def corners(R, t, e):
        c = np.array([[x, y, z] for x in (1, -1) for y in (1, -1) for z in (1, -1)]).T * (e[:, None] / 2)
        return R @ c + t[:, None]
    b1, b2 = corners(R1, t1, e1), corners(R2, t2, e2)
    mx1, mn1, mx2, mn2 = b1.max(0), b1.min(0), b2.max(0), b2.min(0)
    omin, omax = np.maximum(mn1, mn2), np.minimum(mx1, mx2)
    inter = 0.0 if np.min(omax - omin) < 0 else np.prod(omax - omin)
    with np.errstate(invalid="ignore"):
        return inter / (np.prod(mx1 - mn1) + np.prod(mx2 - mn2) - inter)


def test_identical_boxes_far_from_the_origin_give_one():
    t, e = np.array([2.0, 2.0, 2.0]), np.array([1.0, 1.0, 1.0])
    assert np.isnan(nocs_code_iou(I3, t, e, I3, t, e))      # the published code's NaN
    assert aabb_iou(I3, t, e, I3, t, e) == 1.0
    assert oriented_iou(I3, t, e, I3, t, e) == 1.0
    R = Rotation.random(random_state=0).as_matrix()
    for t in (np.array([100.0, -250.0, 700.0]), np.array([1e4, 1e4, 1e4])):
        e = np.array([0.07, 0.21, 0.09])
        assert aabb_iou(R, t, e, R, t, e) == pytest.approx(1.0, abs=1e-12)
        assert oriented_iou(R, t, e, R, t, e) == pytest.approx(1.0, abs=1e-12)
        assert iou_3d(R, t, e, R, t, e, symmetric=True) == pytest.approx(1.0, abs=1e-12)
        assert iou_oriented(R, t, e, R, t, e, symmetric=True) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("seed", [None, 1, 2])
def test_half_size_box_centred_inside_gives_one_eighth(seed):
    R = I3 if seed is None else Rotation.random(random_state=seed).as_matrix()
    t, e = np.array([0.3, -0.1, 0.8]), np.array([0.1, 0.2, 0.15])
    assert aabb_iou(R, t, e, R, t, e / 2) == pytest.approx(0.125, abs=1e-12)
    assert oriented_iou(R, t, e, R, t, e / 2) == pytest.approx(0.125, abs=1e-12)


def _monte_carlo_iou(rng, Ra, ta, ea, Rb, tb, eb, n=500_000):
    x = (rng.random((n, 3)) - 0.5) * ea @ Ra.T + ta          # uniform in box a
    inside_b = np.all(np.abs((x - tb) @ Rb) <= eb / 2, axis=1).mean()
    inter = inside_b * np.prod(ea)
    return inter / (np.prod(ea) + np.prod(eb) - inter)


def test_exact_oriented_iou_agrees_with_monte_carlo():
    rng = np.random.default_rng(0)
    checked = 0
    for seed in range(10):
        Ra, Rb = Rotation.random(2, random_state=seed).as_matrix()
        ea = rng.uniform(0.05, 0.2, 3)
        eb = ea * rng.uniform(0.7, 1.3, 3)
        ta = rng.normal(0, 1, 3)
        tb = ta + rng.normal(0, 0.02, 3)
        exact = oriented_iou(Ra, ta, ea, Rb, tb, eb)
        if exact < 0.15:
            continue
        # 500 000 samples: the estimate's relative standard error is below 0.2 %
        assert exact == pytest.approx(_monte_carlo_iou(rng, Ra, ta, ea, Rb, tb, eb), rel=0.01)
        checked += 1
    assert checked >= 5


def test_known_oriented_overlaps():
    o, e = np.zeros(3), np.ones(3)
    assert oriented_iou(I3, o, e, I3, np.array([0.5, 0, 0]), e) == pytest.approx(1 / 3)       # shared faces
    assert oriented_iou(I3, o, e, I3, np.array([0.3, 0.2, 0]), e) == pytest.approx(0.56 / 1.44)
    assert oriented_iou(I3, o, e, I3, np.array([1.0, 0, 0]), e) == 0.0                      # touching
    assert oriented_iou(I3, o, e, I3, np.array([3.0, 0, 0]), e) == 0.0                      # apart
    octagon = 2 * np.sqrt(2) - 2                       # unit square ∩ the square turned by 45°
    assert oriented_iou(I3, o, e, rot_y(np.pi / 4), o, e) == pytest.approx(octagon / (2 - octagon))
    assert aabb_iou(I3, o, e, rot_y(np.pi / 4), o, e) == pytest.approx(1 / 2)              # √2 × 1 × √2 box


def test_oriented_iou_is_symmetric_in_its_arguments_and_batched():
    rng = np.random.default_rng(1)
    n = 300
    Ra = Rotation.random(n, random_state=5).as_matrix()
    Rb = Ra @ Rotation.from_rotvec(rng.normal(0, 0.3, (n, 3))).as_matrix()
    ea, eb = rng.uniform(0.05, 0.2, (n, 3)), rng.uniform(0.05, 0.2, (n, 3))
    ta = rng.normal(0, 1, (n, 3))
    tb = ta + rng.normal(0, 0.03, (n, 3))
    ab, ba = oriented_iou(Ra, ta, ea, Rb, tb, eb), oriented_iou(Rb, tb, eb, Ra, ta, ea)
    np.testing.assert_allclose(ab, ba, atol=1e-12)
    one = [oriented_iou(Ra[i], ta[i], ea[i], Rb[i], tb[i], eb[i]) for i in range(0, n, 37)]
    np.testing.assert_allclose(ab[::37], one, atol=1e-14)
    assert np.all((ab >= 0) & (ab <= 1))


def test_symmetric_max_equals_the_full_twenty_rotations():
    rng = np.random.default_rng(2)
    n = 40
    Ra = Rotation.random(n, random_state=6).as_matrix()
    Rb = Ra @ Rotation.from_rotvec(rng.normal(0, 0.2, (n, 3))).as_matrix()
    ea = rng.uniform(0.05, 0.2, (n, 3))
    eb = ea * rng.uniform(0.8, 1.2, (n, 3))
    ta = rng.normal(0, 1, (n, 3))
    tb = ta + rng.normal(0, 0.02, (n, 3))
    assert len(distinct_symmetry_steps(20)) == 10
    for fn, sym_fn in ((aabb_iou, iou_3d), (oriented_iou, iou_oriented)):
        full = np.max([fn(Ra, ta, ea, Rb @ rot_y(2 * np.pi * k / 20), tb, eb) for k in range(20)], axis=0)
        np.testing.assert_allclose(sym_fn(Ra, ta, ea, Rb, tb, eb, symmetric=np.ones(n, bool)), full, atol=1e-12)
        np.testing.assert_array_equal(sym_fn(Ra, ta, ea, Rb, tb, eb, symmetric=np.zeros(n, bool)),
                                      fn(Ra, ta, ea, Rb, tb, eb))


def test_worker_processes_give_the_same_oiou(monkeypatch):
    monkeypatch.setattr(iou_mod, "PARALLEL_MIN_PAIRS", 10)
    rng = np.random.default_rng(3)
    n = 200
    Ra = Rotation.random(n, random_state=7).as_matrix()
    Rb = Ra @ Rotation.from_rotvec(rng.normal(0, 0.2, (n, 3))).as_matrix()
    e = rng.uniform(0.05, 0.2, (n, 3))
    t = rng.normal(0, 1, (n, 3))
    sym = rng.random(n) < 0.5
    one = iou_oriented(Ra, t, e, Rb, t + 0.01, e, symmetric=sym)
    two = iou_oriented(Ra, t, e, Rb, t + 0.01, e, symmetric=sym, workers=2)
    np.testing.assert_allclose(two, one, atol=1e-14)
