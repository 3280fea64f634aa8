"""The NOCS protocol (`eval.score --protocol nocs`): hand cases, and agreement with a literal
per-image transcription of the NOCS code's loops on records with distinct scores."""
import numpy as np
import pytest

from eval.ap import POSE_COLUMNS
from eval.iou import iou_3d
from eval.nocs_protocol import greedy_match, nocs_category_aps
from eval.records import jsonable, make_record, validate_record
from eval.rotation import is_symmetric, rotation_error_deg, translation_error_cm
from studies.sample_records import synthesise
from eval.score import evaluate, score_records
from physics.transforms import rot_y

BOTTLE = [0.07, 0.22, 0.07]


def bottle(o, x):
    return {"R": rot_y(0.3), "t": np.array([x, 0.0, 0.6]), "extents": BOTTLE, "handle_visible": False}


def pred_at(gt, score, shift=(0.0, 0.0, 0.0)):
    return {"R": gt["R"], "t": gt["t"] + np.asarray(shift), "extents": gt["extents"], "score": score}


def test_a_swapped_pair_matches_the_other_object():
    # two bottles 10 cm apart; each record's prediction sits exactly on the *other* bottle
    g1, g2 = bottle(1, 0.0), bottle(2, 0.1)
    recs = [make_record("s", "e", "bottle", 1, g1, pred_at(g2, 0.9)),
            make_record("s", "e", "bottle", 2, g2, pred_at(g1, 0.8))]
    ours = score_records(recs)["splits"]["bottle"]["e"]
    nocs = score_records(recs, protocol="nocs")["splits"]["bottle"]["e"]
    assert ours["10deg5cm"] == 0.0 and ours["3D50"] == 0.0        # judged against its own object
    assert nocs["10deg5cm"] == 100.0 and nocs["3D50"] == 100.0    # any same-class object of the scene


def test_a_wild_prediction_leaves_the_pose_columns():
    # object 1 exact; object 2's prediction 1 m away (IoU 0): NOCS drops the pair from pose AP only
    g1, g2 = bottle(1, 0.0), bottle(2, 0.2)
    recs = [make_record("s", "e", "bottle", 1, g1, pred_at(g1, 0.5)),
            make_record("s", "e", "bottle", 2, g2, pred_at(g2, 0.9, (1.0, 0.0, 0.0)))]
    ours = score_records(recs)["splits"]["bottle"]["e"]
    nocs = score_records(recs, protocol="nocs")
    row = nocs["splits"]["bottle"]["e"]
    assert ours["10deg5cm"] == pytest.approx(25.0)                # FP ranked first, 1 of 2 found
    assert row["10deg5cm"] == 100.0 and row["3D25"] == pytest.approx(25.0)
    assert nocs["protocol"] == "nocs" and row["n_gt"] == 2 and row["n_pred"] == 2


def test_no_pose_survivor_gives_zero_not_undefined():
    g = bottle(1, 0.0)
    recs = [make_record("s", "e", "bottle", 1, g, pred_at(g, 0.5, (1.0, 0.0, 0.0)))]
    row = score_records(recs, protocol="nocs")["splits"]["bottle"]["e"]
    assert row["10deg5cm"] == 0.0 and row["3D25"] == 0.0


def test_tied_predictions_take_the_best_pair_first():
    # two predictions with one score, two ground truths; pair costs: p0-g0 3, p0-g1 1, p1-g1 2, p1-g0 9
    pred, gt = np.array([0, 0, 1, 1]), np.array([0, 1, 1, 0])
    cost = np.array([3.0, 1.0, 2.0, 9.0])
    matched = greedy_match(pred, gt, np.full(4, 0.5), cost, np.arange(4), np.ones((1, 4), bool))[0]
    assert matched.tolist() == [False, True, False, True]     # p0-g1 first, then p1 takes g0
    # listed the other way round, the result is the same pairs
    perm = np.array([3, 2, 1, 0])
    again = greedy_match(pred[perm], gt[perm], np.full(4, 0.5), cost[perm], np.arange(4), np.ones((1, 4), bool))[0]
    assert again[np.argsort(perm)].tolist() == matched.tolist()
    # distinct scores: the higher one chooses first, as in the NOCS loop (p1 takes g1, p0 then g0)
    scores = np.array([0.4, 0.4, 0.6, 0.6])
    assert greedy_match(pred, gt, scores, cost, np.arange(4), np.ones((1, 4), bool))[0].tolist() == \
        [True, False, True, False]


# --- a literal transcription of the NOCS code's loops, per image, for records with distinct scores ---

def _arr(pose, key):
    return np.asarray(pose[key], float)


def _voc(matched, scores, n_gt):
    order = np.argsort(-np.asarray(scores), kind="stable")
    hit = np.asarray(matched, bool)[order]
    precision = np.concatenate([[0], np.cumsum(hit) / np.arange(1, len(hit) + 1), [0]])
    recall = np.concatenate([[0], np.cumsum(hit) / n_gt, [1]])
    for i in range(len(precision) - 2, -1, -1):
        precision[i] = max(precision[i], precision[i + 1])
    i = np.flatnonzero(recall[:-1] != recall[1:]) + 1
    return float(np.sum((recall[i] - recall[i - 1]) * precision[i]))


def reference_pose_ap(records, estimator, category, degrees, cm):
    """NOCS `compute_degree_cm_mAP` with use_matches_for_pose=True at one (degrees, cm) pair."""
    recs = [r for r in records if r["estimator"] == estimator and r["category"] == category]
    hits, scores, n_gt = [], [], 0
    for scene in dict.fromkeys(r["scene"] for r in recs):
        here = [r for r in recs if r["scene"] == scene]
        gts = [r["gt"] for r in here if r["gt"] is not None]
        preds = sorted((r["pred"] for r in here if r["pred"] is not None), key=lambda p: -p["score"])
        sym = [bool(is_symmetric(category, g["handle_visible"])) for g in gts]
        iou = np.array([[float(iou_3d(_arr(g, "R"), _arr(g, "t"), _arr(g, "extents"), _arr(p, "R"), _arr(p, "t"),
                                      _arr(p, "extents"), symmetric=s)) for g, s in zip(gts, sym)] for p in preds])
        gt_used, pred_kept = set(), []
        for i in range(len(preds)):                       # compute_3d_matches at IoU 0.1
            for j in np.argsort(-iou[i], kind="stable"):
                if j in gt_used:
                    continue
                if iou[i, j] <= 0.1:
                    break
                gt_used.add(j)
                pred_kept.append(i)
                break
        gts_kept = sorted(gt_used)
        taken = set()
        for i in pred_kept:                               # compute_match_from_degree_cm
            err = [(float(rotation_error_deg(_arr(gts[j], "R"), _arr(preds[i], "R"), sym[j])),
                    float(translation_error_cm(_arr(gts[j], "t"), _arr(preds[i], "t")))) for j in gts_kept]
            hit = False
            for k in np.argsort([d + c for d, c in err], kind="stable"):
                j = gts_kept[k]
                if j in taken or err[k][0] > degrees or err[k][1] > cm:
                    continue
                taken.add(j)
                hit = True
                break
            hits.append(hit)
            scores.append(preds[i]["score"])
        n_gt += len(gts_kept)
    return _voc(hits, scores, n_gt)


def test_agrees_with_a_literal_transcription_of_the_nocs_loops():
    records = [validate_record(jsonable(r)) for r in synthesise(40, seed=7, objects=(2, 5))]
    assert len({r["pred"]["score"] for r in records if r["pred"]}) == sum(r["pred"] is not None for r in records)
    metrics = score_records(records, protocol="nocs")["per_category"]
    compared = 0
    for category, rows in metrics.items():
        for estimator, row in rows.items():
            for col, (deg, cm) in POSE_COLUMNS.items():
                want = 100 * reference_pose_ap(records, estimator, category, deg, cm)
                assert row[col] == pytest.approx(want, abs=1e-9), (category, estimator, col)
                compared += want > 0
    assert compared > 20


def test_without_the_iou_filter_it_is_the_default_protocol_on_one_object_scenes():
    # one object and no spurious prediction per scene: nothing else to match, so only the filter can differ
    records = [validate_record(jsonable(r)) for r in synthesise(60, seed=2, objects=(1, 1)) if r["gt"] is not None]
    table = evaluate(records, pairs=True)
    ours = score_records(records)["per_category"]
    changed = 0
    for category, rows in ours.items():
        for estimator, row in rows.items():
            sel = (table.estimator == estimator) & (table.category == category)
            aps, _ = nocs_category_aps(table.pairs, table.score, sel & table.has_gt, sel & table.has_pred,
                                       table.key, use_matches_for_pose=False)
            filtered, _ = nocs_category_aps(table.pairs, table.score, sel & table.has_gt, sel & table.has_pred, table.key)
            for col in POSE_COLUMNS:
                assert 100 * aps[col] == pytest.approx(row[col], abs=1e-9)
                changed += abs(100 * filtered[col] - row[col]) > 1e-6
    assert changed > 0   # while the filter itself does move figures
