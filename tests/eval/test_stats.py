import numpy as np
import pytest
from scipy.stats import binomtest

from eval.stats import mcnemar_exact, paired_bootstrap, wilson_interval


@pytest.mark.parametrize("k,n", [(0, 1), (1, 1), (0, 10), (3, 10), (10, 10), (57, 100), (199, 200), (500, 1000)])
def test_wilson_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    ci90 = binomtest(k, n).proportion_ci(confidence_level=0.9, method="wilson")
    assert wilson_interval(k, n, 0.9) == pytest.approx((ci90.low, ci90.high), abs=1e-12)


def test_wilson_edge_cases():
    assert all(np.isnan(wilson_interval(0, 0)))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
    for n in (29, 40, 41, 58):  # a closed form rounds to 1 - 1e-16 at some n; the bounds stay exact
        assert wilson_interval(n, n)[1] == 1.0 and wilson_interval(0, n)[0] == 0.0


def test_grasp_chart_draws_all_success_and_all_failure_bars(tmp_path):
    from eval.reports import grasp_bar_chart

    def record(est, category, success):
        return {"estimator": est, "category": category, "gt": {}, "grasp": {"success": success}}

    records = ([record("a", "bottle", True)] * 40 + [record("a", "mug", False)] * 29
               + [record("b", "bottle", i % 2 == 0) for i in range(41)])
    assert grasp_bar_chart(records, tmp_path / "g.png").stat().st_size > 0


def _pairs(only_a, only_b, both, neither):
    a = [True] * only_a + [False] * only_b + [True] * both + [False] * neither
    b = [False] * only_a + [True] * only_b + [True] * both + [False] * neither
    return np.array(a), np.array(b)


def test_mcnemar_exact_by_hand():
    # 1 vs 6 discordant pairs: p = 2 * (C(7,0) + C(7,1)) / 2^7 = 16/128
    r = mcnemar_exact(*_pairs(1, 6, 5, 3))
    assert (r["n"], r["only_a"], r["only_b"]) == (15, 1, 6)
    assert r["p_value"] == pytest.approx(0.125)
    # 2 vs 8: p = 2 * (1 + 10 + 45) / 1024
    assert mcnemar_exact(*_pairs(8, 2, 0, 0))["p_value"] == pytest.approx(112 / 1024)
    assert mcnemar_exact(*_pairs(3, 3, 4, 0))["p_value"] == 1.0     # balanced: capped at 1
    assert mcnemar_exact(*_pairs(0, 0, 4, 4))["p_value"] == 1.0     # no discordant pairs
    with pytest.raises(ValueError):
        mcnemar_exact([True], [True, False])


def test_paired_bootstrap_matches_resampling_trials():
    a, b = _pairs(12, 4, 30, 14)
    r = paired_bootstrap(a, b, n_boot=20000, seed=1)
    assert r["n"] == 60 and r["diff"] == pytest.approx(8 / 60)
    # brute force: resample trial indices
    rng = np.random.default_rng(2)
    idx = rng.integers(0, 60, (20000, 60))
    d = (a[idx].mean(1) - b[idx].mean(1))
    lo, hi = np.quantile(d, [0.025, 0.975])
    assert r["ci_low"] == pytest.approx(lo, abs=0.02) and r["ci_high"] == pytest.approx(hi, abs=0.02)
    assert paired_bootstrap(a, b, n_boot=2000, seed=5) == paired_bootstrap(a, b, n_boot=2000, seed=5)


def test_paired_bootstrap_without_differences():
    a, b = _pairs(0, 0, 5, 5)
    r = paired_bootstrap(a, b, n_boot=500)
    assert (r["diff"], r["ci_low"], r["ci_high"], r["p_value"]) == (0.0, 0.0, 0.0, 1.0)
    r = paired_bootstrap(*_pairs(40, 0, 0, 0), n_boot=500)
    assert r["p_value"] == 1 / 500                               # the resolution, not 0
    assert np.isnan(paired_bootstrap([], [])["diff"])
