"""Table I intervals that resample instances and scenes (eval.pose_intervals) and their place in
metrics.json and the printed tables."""
from types import SimpleNamespace

import numpy as np
import pytest

from eval.ap import average_precision
from eval.pose_intervals import (BootstrapConfig, IntervalScorer, ReplicateWeights, variance_components,
                                 weighted_ap)
from eval.records import jsonable, make_record
from eval.score import score, score_records
from eval.tables import report
from physics.transforms import rot_y
from studies.sample_records import synthesise


def test_weighted_ap_equals_ap_of_repeated_records():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 40))
        scores = rng.integers(0, 6, n).astype(float)  # many ties: blocks must stay blocks
        tp = rng.random(n) < 0.6
        weights = rng.integers(0, 4, (5, n)).astype(float)
        n_gt_base = int(tp.sum()) + int(rng.integers(0, 5))
        gt_weights = rng.integers(0, 4, (5, n_gt_base)).astype(float)
        gt_weights[:, :int(tp.sum())] = weights[:, tp]  # a true positive's ground truth weighs as it does
        got = weighted_ap(scores, tp, weights, gt_weights.sum(axis=1))
        for b in range(5):
            k = weights[b].astype(int)
            want = average_precision(np.repeat(scores, k), np.repeat(tp, k), int(gt_weights[b].sum()))
            assert got[b] == pytest.approx(want, nan_ok=True)


def test_draws_resample_instances_within_their_category_and_leave_unlabelled_records_alone():
    scene = np.array(["s0", "s0", "s1", "s2", "s2"])
    instance = np.array(["bottle-0", "mug-0", "bottle-1", "mug-1", ""])
    category = np.array(["bottle", "mug", "bottle", "mug", "bottle"])
    w = ReplicateWeights.draw(scene, instance, category, BootstrapConfig(n_boot=200, seed=1))
    inst = w.mode("instances", np.arange(5))
    assert np.all(inst[:, [0, 2]].sum(axis=1) == 2) and np.all(inst[:, [1, 3]].sum(axis=1) == 2)
    assert np.all(inst[:, 4] == 1)
    scenes = w.mode("scenes", np.arange(5))
    assert np.all(scenes[:, 0] == scenes[:, 1]) and np.all(scenes[:, 3] == scenes[:, 4])
    assert np.all(scenes[:, [0, 2, 3]].sum(axis=1) == 3)
    assert np.array_equal(w.mode("both", np.arange(5)), inst * scenes)
    with pytest.raises(ValueError, match="unknown bootstrap mode"):
        w.mode("objects", np.arange(5))


def _hit_table(hit: np.ndarray) -> SimpleNamespace:
    """An ErrorTable-like view of one estimator's mug records: `hit` within 10°/5 cm or 30° off."""
    n = len(hit)
    return SimpleNamespace(estimator=np.full(n, "e"), category=np.full(n, "mug"), has_gt=np.ones(n, bool),
                           has_pred=np.ones(n, bool), score=np.linspace(1, 0, n), rot_err=np.where(hit, 1.0, 30.0),
                           trans_err=np.ones(n), iou3d=np.ones(n), oiou=np.ones(n))


def _recall_half_width(hit, instance, scene) -> float:
    table = _hit_table(hit)
    scorer = IntervalScorer(table, scene, instance, BootstrapConfig(n_boot=400, seed=0))
    row = scorer.row("e", ["mug"], {"recall_10deg5cm": 100.0 * hit.mean()})
    return row["recall_10deg5cm"]["half_width"]


def _dataset(rng, instance_sd: float, n=300, instances=10, scenes=120):
    inst = rng.integers(0, instances, n)
    scene = rng.integers(0, scenes, n)
    logit = rng.normal(0, instance_sd, instances)[inst]
    hit = rng.random(n) < 1 / (1 + np.exp(-logit))
    return hit, np.array([f"mug-{i}" for i in inst]), np.array([f"s{j}" for j in scene])


def test_interval_matches_the_binomial_one_without_instance_or_scene_effects():
    # the product-weight bootstrap alone counts object noise three times (width x1.7); the
    # corrected variance does not
    rng = np.random.default_rng(0)
    widths, binomial = [], []
    for _ in range(8):
        hit, inst, scene = _dataset(rng, 0.0)
        widths.append(_recall_half_width(hit, inst, scene))
        binomial.append(100 * 1.96 * np.sqrt(hit.mean() * (1 - hit.mean()) / len(hit)))
    assert np.mean(widths) == pytest.approx(np.mean(binomial), rel=0.15)


def test_interval_widens_with_an_instance_effect_as_the_true_spread_does():
    rng = np.random.default_rng(1)
    estimates, widths = [], []
    for k in range(60):
        hit, inst, scene = _dataset(rng, 1.2)
        estimates.append(100 * hit.mean())
        if k < 10:
            widths.append(_recall_half_width(hit, inst, scene))
    true_half_width = 1.96 * np.std(estimates, ddof=1)
    binomial = 100 * 1.96 * np.sqrt(0.25 / 300)
    assert true_half_width > 1.5 * binomial  # the effect is there
    assert np.mean(widths) == pytest.approx(true_half_width, rel=0.3)


def test_variance_components_are_non_negative_and_add_up():
    parts = variance_components(10.0, 4.0, 3.0)  # object noise 3: instance 1, scene 0
    assert parts == {"instance": 1.0, "scene": 0.0, "object": 3.0, "total": 4.0}
    assert variance_components(1.0, 4.0, 3.0)["total"] == 7.0  # no object part below V_inst + V_scene
    assert variance_components(30.0, 4.0, 3.0) == {"instance": 1.0, "scene": 0.0, "object": 3.0, "total": 4.0}
    parts = variance_components(12.0, 5.0, 4.0)  # nothing clipped: 2 (5 + 4) - 12
    assert parts["total"] == 6.0 and parts["object"] == 3.0


def _instanced(records):
    """The synthetic records with an `instance` per ground truth: 4 instances per category."""
    out = []
    for r in records:
        r = dict(r)
        if r["gt"] is not None:
            r["instance"] = f"{r['category']}-test-{hash((r['scene'], r['object'])) % 4:03d}"
        out.append(jsonable(r))
    return out


def test_score_writes_intervals_around_every_table_cell():
    records = _instanced(synthesise(120, seed=2))
    metrics = score_records(records)
    assert metrics["intervals"]["instances_known"] and metrics["intervals"]["n_boot"] == 1000
    for group in ("splits", "per_category"):
        for rows in metrics[group].values():
            for row in rows.values():
                for column in ("3D25", "3D50", "10deg5cm", "10deg10cm", "recall_10deg5cm"):
                    ci = row["ci95"][column]
                    assert ci["low"] <= row[column] <= ci["high"]
                    assert ci["half_width"] > 0 or row[column] in (0.0, 100.0)
    printed = report(metrics)
    assert "test instances and scenes resampled" in printed
    low = metrics["splits"]["all"]["synthetic-medium"]["ci95"]["3D50"]["low"]
    assert f"{low:.1f}" in printed
    assert "intervals" not in score_records(records, protocol="nocs")
    assert "ci95" not in score(records, intervals=None).metrics["splits"]["all"]["synthetic-medium"]


def test_records_without_instances_are_resampled_by_scene_only():
    metrics = score_records([jsonable(r) for r in synthesise(60, seed=4)])
    assert metrics["intervals"]["instances_known"] is False
    assert "ci95" in metrics["splits"]["all"]["synthetic-precise"]


def test_paired_grasp_rows_state_the_half_width():
    R = rot_y(0.2)
    records = []
    for i in range(30):
        gt = {"R": R, "t": [0.0, 0.0, 0.6], "extents": [0.07, 0.2, 0.07], "handle_visible": False}
        pred = {"R": R, "t": [0.0, 0.0, 0.6], "extents": [0.07, 0.2, 0.07], "score": 0.5}
        records.append(make_record(f"s{i}", "stereopose", "bottle", 1, gt, pred, {"success": i % 2 == 0}, 0.1,
                                   instance=f"bottle-test-{i % 5:03d}"))
        records.append(make_record(f"s{i}", "other", "bottle", 1, gt, pred, {"success": i % 3 != 0}, 0.1,
                                   instance=f"bottle-test-{i % 5:03d}"))
    paired = score_records(records)["paired"]["estimators"]["other"]
    assert paired["half_width"] == pytest.approx((paired["ci_high"] - paired["ci_low"]) / 2)
    assert f"{100 * paired['half_width']:.1f}" in report(score_records(records))
