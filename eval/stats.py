"""Success-rate intervals and paired comparisons of grasp outcomes (docs/design.md §statistics).

Paired tests compare two estimators on identical trials (same scene, same object, same saved
physics state), so they test the difference in success while discounting trial difficulty.
"""
from __future__ import annotations

import numpy as np
from scipy.stats import binom, binomtest


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (no continuity correction) of k successes in n trials: scipy's
    `binomtest(k, n).proportion_ci(confidence, method="wilson")`, with the bounds exactly 0 at
    k = 0 and exactly 1 at k = n. Returns (nan, nan) for n = 0."""
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return float("nan"), float("nan")
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    low = 0.0 if k == 0 else max(0.0, float(ci.low))  # exact at the ends (charts draw |rate - bound|)
    high = 1.0 if k == n else min(1.0, float(ci.high))
    return low, high


def _paired(a, b) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, bool).reshape(-1)
    b = np.asarray(b, bool).reshape(-1)
    if a.shape != b.shape:
        raise ValueError(f"paired outcomes need equal lengths, got {a.size} and {b.size}")
    return a, b


def mcnemar_exact(a, b) -> dict:
    """Exact (binomial) two-sided McNemar test on paired successes `a`, `b` (bool arrays).

    With n01 = trials only `a` succeeds and n10 = trials only `b` succeeds, p =
    min(1, 2·P[X ≤ min(n01, n10)]) for X ~ Binomial(n01 + n10, 1/2); p = 1 without discordant
    trials."""
    a, b = _paired(a, b)
    only_a, only_b = int(np.sum(a & ~b)), int(np.sum(~a & b))
    n = only_a + only_b
    p = 1.0 if n == 0 else min(1.0, 2.0 * float(binom.cdf(min(only_a, only_b), n, 0.5)))
    return {"n": int(a.size), "only_a": only_a, "only_b": only_b, "p_value": p}


def paired_bootstrap(a, b, n_boot: int = 10000, confidence: float = 0.95, seed: int = 0) -> dict:
    """Paired bootstrap of the success-rate difference rate(a) − rate(b).

    Trials are resampled with replacement (the pairs stay together), `n_boot` times with
    `np.random.default_rng(seed)`. For binary outcomes a resample's difference depends only on
    how many drawn trials are "only a" and "only b" successes, which is multinomial: that is
    drawn directly (the same distribution as resampling indices, at O(n_boot) cost). Returns
    the observed difference, the percentile interval, and a two-sided bootstrap p-value: twice
    the smaller tail of the resampled differences about 0, within [1/n_boot, 1] (1/n_boot is
    its resolution: read it as "p < 1/n_boot")."""
    a, b = _paired(a, b)
    n = a.size
    if n == 0:
        return {"n": 0, "diff": float("nan"), "ci_low": float("nan"), "ci_high": float("nan"),
                "p_value": float("nan")}
    only_a, only_b = int(np.sum(a & ~b)), int(np.sum(~a & b))
    probs = np.array([only_a, only_b, n - only_a - only_b], float) / n
    counts = np.random.default_rng(seed).multinomial(n, probs, size=n_boot)
    diffs = (counts[:, 0] - counts[:, 1]) / n
    alpha = 1.0 - confidence
    lo, hi = np.quantile(diffs, [alpha / 2, 1 - alpha / 2])
    p = min(1.0, max(2.0 * min(np.mean(diffs <= 0), np.mean(diffs >= 0)), 1.0 / n_boot))
    return {"n": int(n), "diff": (only_a - only_b) / n, "ci_low": float(lo), "ci_high": float(hi),
            "p_value": float(p)}
