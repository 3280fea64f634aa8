"""Per-sample preprocessing shared by the loader and the estimator (pure numpy functions).

Crop pixel (i, j) of an S x S crop has its centre at crop coordinates (x, y) = (j + .5, i + .5);
`*_uv` arrays hold such (x, y) pairs. Resizing to the model's crop size S' keeps the crop box
(u0, v0, size) in the full image, so geometry stays consistent with the stored intrinsics.
"""
from __future__ import annotations

import cv2
import numpy as np


def nearest_source_index(src_size: int, dst_size: int) -> np.ndarray:
    """(dst_size,) source rows/cols whose pixel contains each destination pixel centre."""
    centres = (np.arange(dst_size) + 0.5) * (src_size / dst_size)
    return np.minimum(centres.astype(np.int64), src_size - 1)


def resize_rgb_area(rgb: np.ndarray, size: int) -> np.ndarray:
    """(S, S, 3) uint8 -> (size, size, 3) uint8 by area interpolation (identity when equal)."""
    if rgb.shape[0] == size and rgb.shape[1] == size:
        return rgb
    return cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA)


def sample_mask_pixels(mask: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """(m, 2) int64 (row, col) of pixels inside the (H, W) bool mask; with replacement only when
    the mask has fewer than m pixels. Raises ValueError on an empty mask."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        raise ValueError("cannot sample pixels from an empty mask")
    pick = rng.choice(len(rows), size=m, replace=len(rows) < m)
    return np.stack([rows[pick], cols[pick]], axis=1)


def pixels_to_uv(pixels: np.ndarray) -> np.ndarray:
    """(m, 2) (row, col) -> (m, 2) float32 crop coordinates (x, y) of the pixel centres."""
    return np.stack([pixels[:, 1] + 0.5, pixels[:, 0] + 0.5], axis=1).astype(np.float32)


def normalize_rgb(rgb: np.ndarray, mean: tuple[float, ...], std: tuple[float, ...]) -> np.ndarray:
    """(H, W, 3) float RGB in [0, 1] -> (3, H, W) float32 (x - mean) / std."""
    out = (rgb.astype(np.float32) - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)
    return np.ascontiguousarray(out.transpose(2, 0, 1))


def colour_jitter(rgbs: list[np.ndarray], rng: np.random.Generator, brightness: float, contrast: float,
                  saturation: float, noise: float) -> list[np.ndarray]:
    """Photometric-only augmentation of float RGB images in [0, 1] (geometry untouched).

    One brightness/contrast/saturation draw is shared by all images (one camera pair); the
    Gaussian pixel noise is independent per image. Results are clipped to [0, 1].
    """
    def factor(amount: float) -> float:
        return float(rng.uniform(1.0 - amount, 1.0 + amount)) if amount > 0 else 1.0

    b, c, s = factor(brightness), factor(contrast), factor(saturation)
    out = []
    for rgb in rgbs:
        x = rgb * b
        x = (x - x.mean()) * c + x.mean()
        grey = x @ np.array([0.299, 0.587, 0.114], np.float32)
        x = (x - grey[..., None]) * s + grey[..., None]
        if noise > 0:
            x = x + rng.normal(0.0, noise, x.shape).astype(np.float32)
        out.append(np.clip(x, 0.0, 1.0).astype(np.float32))
    return out
