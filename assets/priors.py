"""Mean shape priors per category: 1024 NOCS points averaged over the train instances.

The prior is the free-support Wasserstein-2 barycenter of the train instances' surface point
sets: starting from one instance, each iteration matches the current points one-to-one to every
instance (optimal assignment on squared distances) and moves each point to the mean of its
matches. `python -m assets.priors` recomputes and writes `assets/data/priors.npz`.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from assets.categories import DEFAULT_COUNTS, check_category
from assets.instance import make_asset
from assets.pointsets import model_points_nocs

PRIORS_PATH = Path(__file__).parent / "data" / "priors.npz"
PRIOR_POINTS = 1024


def barycenter(point_sets: list[np.ndarray], iterations: int = 20) -> np.ndarray:
    """Free-support W2 barycenter (n, 3) of equally sized point sets [(n, 3), ...]."""
    current = point_sets[0].copy()
    for _ in range(iterations):
        total = np.zeros_like(current)
        for points in point_sets:
            _, match = linear_sum_assignment(cdist(current, points, "sqeuclidean"))
            total += points[match]
        updated = total / len(point_sets)
        if np.abs(updated - current).max() < 1e-7:
            return updated
        current = updated
    return current


def compute_prior(category: str, n_instances: int = DEFAULT_COUNTS["train"],
                  n_points: int = PRIOR_POINTS, iterations: int = 20) -> np.ndarray:
    """(n_points, 3) mean shape of the first `n_instances` train instances, clipped to [0,1]^3."""
    check_category(category)
    sets = [model_points_nocs(make_asset(category, "train", i), n_points) for i in range(n_instances)]
    return np.clip(barycenter(sets, iterations), 0.0, 1.0).astype(np.float32)


@lru_cache(maxsize=None)
def _shipped() -> dict[str, np.ndarray]:
    if not PRIORS_PATH.exists():
        raise FileNotFoundError(f"shape priors missing at {PRIORS_PATH}; run `python -m assets.build_priors`")
    with np.load(PRIORS_PATH) as data:
        return {k: data[k] for k in data.files}


def load_prior(category: str) -> np.ndarray:
    """(1024, 3) float32 NOCS mean shape of `category`, from the shipped file."""
    check_category(category)
    prior = _shipped()[category].copy()
    prior.setflags(write=False)
    return prior
