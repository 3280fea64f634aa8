"""Depth corruption for training the RGB-D estimator on exact depth without making it brittle:
Gaussian noise, random elliptical holes (missing readings) and pushed-back blobs (a sensor
seeing through the glass onto what lies behind it). Pure numpy on one (S, S) crop.
"""
from __future__ import annotations

import numpy as np

from perception.baselines.spd.config import SPDDataConfig


def random_ellipse(shape: tuple[int, int], centre: tuple[float, float], radii: tuple[float, float],
                   angle: float) -> np.ndarray:
    """(H, W) bool: pixel centres inside the ellipse (row, col centre; radii in pixels)."""
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float64)
    dy, dx = rows - centre[0], cols - centre[1]
    c, s = np.cos(angle), np.sin(angle)
    a, b = (c * dx + s * dy) / radii[0], (-s * dx + c * dy) / radii[1]
    return a * a + b * b <= 1.0


def blobs_covering(region: np.ndarray, fraction: float, rng: np.random.Generator, max_blobs: int = 8) -> np.ndarray:
    """Union of random ellipses centred on `region` pixels until it covers ~`fraction` of it."""
    out = np.zeros_like(region, bool)
    pixels = np.argwhere(region)
    total = len(pixels)
    if total == 0 or fraction <= 0:
        return out
    size = max(region.shape)
    for _ in range(max_blobs):
        if (out & region).sum() >= fraction * total:
            break
        centre = pixels[rng.integers(total)]
        radii = tuple(rng.uniform(0.04, 0.2, 2) * size)
        out |= random_ellipse(region.shape, (float(centre[0]), float(centre[1])), radii, float(rng.uniform(0, np.pi)))
    return out & region


def corrupt_depth(depth: np.ndarray, mask: np.ndarray, rng: np.random.Generator, config: SPDDataConfig) -> np.ndarray:
    """A corrupted copy of `depth` (S, S) inside `mask` (with probability `augment_probability`):
    noise of std U(0, noise_std), pushed-back blobs over U(0, outlier_fraction) of the mask
    (shift per blob in `outlier_shift`), holes (0) over U(0, hole_fraction) of it."""
    out = np.array(depth, np.float32)
    if rng.random() >= config.augment_probability:
        return out
    valid = mask & (out > 0)
    sigma = rng.uniform(0.0, config.noise_std)
    out[valid] += rng.normal(0.0, sigma, int(valid.sum())).astype(np.float32)
    for _ in range(int(rng.integers(0, 3))):
        blob = blobs_covering(valid, rng.uniform(0, config.outlier_fraction) / 2, rng, max_blobs=3)
        out[blob] += np.float32(rng.uniform(*config.outlier_shift))
    holes = blobs_covering(valid, rng.uniform(0, config.hole_fraction), rng)
    out[holes] = 0.0
    return out
