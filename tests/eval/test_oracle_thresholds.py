"""The noisy oracle passes the thresholds its name promises, strictly (no help from the tolerance)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.records import make_record
from eval.rotation import is_symmetric, rotation_error_deg, translation_error_cm
from eval.score import PROTOCOLS, score_records
from perception.oracle import NOISE_SHORTFALL, OracleEstimator

EXTENTS = {"bottle": [0.07, 0.22, 0.07], "mug": [0.12, 0.10, 0.09]}


def truth(n=200, seed=0):
    rng = np.random.default_rng(seed)
    cats = ["mug" if i % 2 else "bottle" for i in range(n)]
    rotations = Rotation.random(n, random_state=seed).as_matrix()
    return [{"slot": i + 1, "category": c, "R": rotations[i],
             "t": np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1), rng.uniform(0.4, 0.9)]),
             "extents": np.array(EXTENTS[c]), "handle_visible": c == "mug"} for i, c in enumerate(cats)]


def test_oracle_5mm_5deg_is_strictly_within_5mm_and_5deg():
    objects = truth()
    estimates = {e.slot: e for e in OracleEstimator(rotation_noise_deg=5, translation_noise_m=0.005).estimate(None, objects)}
    gt_R = np.array([o["R"] for o in objects])
    pred_R = np.array([estimates[o["slot"]].R for o in objects])
    geodesic = rotation_error_deg(gt_R, pred_R, np.zeros(len(objects), bool))
    shift = translation_error_cm(np.array([o["t"] for o in objects]), np.array([estimates[o["slot"]].t for o in objects]))
    assert np.all(geodesic < 5.0) and np.all(shift < 0.5)                     # strictly, in raw floats
    assert np.all(geodesic > 5.0 * (1 - 2 * NOISE_SHORTFALL)) and np.all(shift > 0.5 * (1 - 2 * NOISE_SHORTFALL))


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_oracle_5mm_5deg_scores_full_marks_at_5deg_and_at_5mm(protocol):
    objects = truth(40, seed=1)
    oracle = OracleEstimator(rotation_noise_deg=5, translation_noise_m=0.005)
    records = []
    for o, e in zip(objects, oracle.estimate(None, objects)):
        gt = {k: o[k] for k in ("R", "t", "extents", "handle_visible")}
        pred = {"R": e.R, "t": e.t, "extents": e.extents, "score": 1.0}
        records.append(make_record(f"s{o['slot']}", oracle.name, o["category"], o["slot"], gt, pred))
    assert oracle.name == "oracle_5mm_5deg"
    for row in score_records(records, protocol=protocol)["per_category"].values():
        r = row["oracle_5mm_5deg"]
        assert (r["5deg2cm"], r["5deg5cm"], r["10deg2cm"], r["rot_err_deg"] < 5.0) == (100.0, 100.0, 100.0, True)
    assert is_symmetric("bottle", False) and not is_symmetric("mug", True)   # both error kinds are covered
