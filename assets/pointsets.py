"""Point-set utilities shared by priors and training targets."""
from __future__ import annotations

from functools import lru_cache

import numpy as np


def farthest_point_sample(points: np.ndarray, n: int, start: int = 0) -> np.ndarray:
    """Indices (n,) of a farthest-point subsample of points (P, 3), deterministic from `start`."""
    if n > len(points):
        raise ValueError(f"cannot pick {n} of {len(points)} points")
    chosen = np.empty(n, np.int64)
    chosen[0] = start
    dist = np.full(len(points), np.inf)
    for k in range(1, n):
        dist = np.minimum(dist, ((points - points[chosen[k - 1]]) ** 2).sum(1))
        chosen[k] = int(np.argmax(dist))
    return chosen


def model_points_nocs(asset, n: int = 1024, oversample: int = 8, seed: int = 0) -> np.ndarray:
    """(n, 3) evenly spread surface points of `asset` in NOCS coordinates (float64, read-only).

    Cached per (asset geometry, n, oversample, seed).
    """
    return _model_points(asset.mesh_hash, asset, n, oversample, seed)


@lru_cache(maxsize=512)
def _model_points(mesh_hash: str, asset, n: int, oversample: int, seed: int) -> np.ndarray:
    dense = asset.sample_surface(n * oversample, seed=seed)
    points = asset.to_nocs(dense[farthest_point_sample(dense, n)])
    points.setflags(write=False)
    return points
