"""Object points from a depth crop: pick mask pixels with a reading, back-project them, normalise.

Crop pixel (i, j) of an S x S crop of box (u0, v0, size) has its centre at full-image
(u, v) = (u0 + (j + .5) size / S, v0 + (i + .5) size / S) (perception.crops); a point is
z K^-1 (u, v, 1).
"""
from __future__ import annotations

import numpy as np

from perception.stereopose.preprocess import pixels_to_uv, sample_mask_pixels


def crop_to_full(uv_crop: np.ndarray, box: np.ndarray, crop_size: int) -> np.ndarray:
    """(n, 2) crop coordinates (x, y) in [0, S] -> full-image pixel coordinates, box = (u0, v0, size)."""
    return np.asarray(box[:2], np.float64) + np.asarray(uv_crop, np.float64) * (float(box[2]) / crop_size)


def backproject(uv: np.ndarray, z: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(n, 2) pixels and (n,) z-depths -> (n, 3) camera points (OpenCV pinhole, no skew)."""
    K = np.asarray(K, np.float64)
    x = (uv[:, 0] - K[0, 2]) / K[0, 0]
    y = (uv[:, 1] - K[1, 2]) / K[1, 1]
    z = np.asarray(z, np.float64)
    return np.stack([x * z, y * z, z], axis=1)


def normalise_points(points: np.ndarray, unit: float) -> tuple[np.ndarray, np.ndarray]:
    """((points - median) / unit as float32, median (3,)): the network's point input."""
    centre = np.median(points, axis=0)
    return ((points - centre) / unit).astype(np.float32), centre


def object_points(depth: np.ndarray, mask: np.ndarray, box: np.ndarray, K: np.ndarray, n: int,
                  rng: np.random.Generator, min_points: int) -> dict[str, np.ndarray] | None:
    """n pixels of `mask` (S, S) with depth > 0, their crop coordinates 'uv' (n, 2) float32,
    'pixels' (n, 2) (row, col) and camera 'points' (n, 3) float64; None with fewer than
    `min_points` such pixels (drawn with replacement when fewer than n)."""
    valid = mask & np.isfinite(depth) & (depth > 0)
    if int(valid.sum()) < max(min_points, 1):
        return None
    pixels = sample_mask_pixels(valid, n, rng)
    uv = pixels_to_uv(pixels)
    points = backproject(crop_to_full(uv, box, depth.shape[0]), depth[pixels[:, 0], pixels[:, 1]], K)
    return {"uv": uv, "pixels": pixels, "points": points, "valid_pixels": np.int64(valid.sum())}
