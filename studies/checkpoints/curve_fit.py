"""The learning curve's trend: AP = a + b ln(samples), and how far the points let it be trusted.

    fit = log_fit([8e4, 9e4, 1e5], [30.1, 31.0, 31.4])        # {"a", "b", "per_doubling", ...}
    samples_to_reach(fit, 57.8)                               # samples at which the fit reaches 57.8
    band = bootstrap_fit(samples, rows_per_point, "bottle", "10deg5cm", target=57.8)

`bootstrap_fit` resamples the validation objects (within each category, the same draws for every
point of one estimator, since its checkpoints are measured on the same objects) and refits, so
the slope and the extrapolated sample count come with 95 % intervals. Points spanning a narrow
range of samples give wide intervals: that is what the band is for.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np


def log_fit(samples: list[float], values: list[float]) -> dict | None:
    """AP = a + b ln(samples) by least squares; None with fewer than two distinct sample counts."""
    x, y = np.log(np.asarray(samples, float)), np.asarray(values, float)
    if len(set(x.tolist())) < 2:
        return None
    b, a = np.polyfit(x, y, 1)
    residual = y - (a + b * x)
    return {"a": float(a), "b": float(b), "per_doubling": float(b * math.log(2)),
            "rms_residual": float(np.sqrt(np.mean(residual ** 2))), "points": len(x)}


def samples_to_reach(fit: dict | None, target: float) -> float | None:
    """The sample count at which the fitted trend reaches `target` (None when it does not rise, or
    only beyond 1e300 samples)."""
    if fit is None or fit["b"] <= 1e-12:
        return None
    exponent = (target - fit["a"]) / fit["b"]
    return float(math.exp(exponent)) if exponent < 690 else None


def _object_keys(rows: list[dict]) -> list[tuple]:
    return [(r["category"], r.get("kind"), r["instance"], r["slot"]) for r in rows]


def bootstrap_fit(samples: list[float], rows_per_point: list[list[dict]], category: str, column: str,
                  score: Callable[[list[dict]], dict], target: float | None = None, n_boot: int = 300,
                  seed: int = 0) -> dict | None:
    """95 % intervals of the fit's AP per doubling (and, given `target`, of the samples to reach it)
    over `n_boot` paired resamplings of the objects. `score(rows)` is the AP table
    ({category or "mean": {column: AP}}); every point must list the same objects in one order.
    None when the points span fewer than two sample counts."""
    if len(set(samples)) < 2:
        return None
    keys = _object_keys(rows_per_point[0])
    if any(_object_keys(rows) != keys for rows in rows_per_point[1:]):
        raise ValueError("the points do not measure the same objects in the same order")
    by_category: dict[str, list[int]] = {}
    for i, key in enumerate(keys):
        by_category.setdefault(key[0], []).append(i)
    rng = np.random.default_rng(seed)
    slopes, reach = [], []
    for _ in range(n_boot):
        picked = [int(i) for idx in by_category.values() for i in rng.choice(idx, len(idx))]
        values = [score([rows[i] for i in picked])[category][column] for rows in rows_per_point]
        fit = log_fit(samples, values)
        slopes.append(fit["per_doubling"])
        if target is not None:
            to_reach = samples_to_reach(fit, target)
            reach.append(math.inf if to_reach is None else to_reach)
    out = {"per_doubling_ci95": [float(v) for v in np.percentile(slopes, [2.5, 97.5])],
           "rising_fraction": float(np.mean(np.asarray(slopes) > 0)), "n_boot": n_boot,
           "samples_span": [float(min(samples)), float(max(samples))]}
    if target is not None:
        bounds = np.percentile(reach, [2.5, 97.5], method="nearest")
        out["samples_to_target_ci95"] = [None if math.isinf(v) else float(v) for v in bounds]  # None: never
    return out
