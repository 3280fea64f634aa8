"""Stereo crops that share rows and scale (so epipolar lines stay crop rows), docs/design.md §stereopose.

A `CropBox` (u0, v0, size) covers the full-image square [u0, u0 + size) x [v0, v0 + size) in
OpenCV pixel coordinates (pixel centres at integers). Crop pixel (row i, column j) of an S x S
crop has its centre at full-image (u, v) = (u0 + (j + 0.5) size / S, v0 + (i + 0.5) size / S).
The left and right boxes of one object have the same v0 and size.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class CropBox:
    u0: float
    v0: float
    size: float

    def as_array(self) -> np.ndarray:
        return np.array([self.u0, self.v0, self.size], np.float32)

    def pixel_centres(self, crop_size: int) -> np.ndarray:
        """(S*S, 2) full-image (u, v) of the crop's pixel centres, row-major."""
        step = self.size / crop_size
        c = (np.arange(crop_size) + 0.5) * step
        v, u = np.meshgrid(self.v0 + c, self.u0 + c, indexing="ij")
        return np.stack([u.ravel(), v.ravel()], 1)

    def to_full(self, ij: np.ndarray, crop_size: int) -> np.ndarray:
        """Full-image (u, v) (N, 2) of crop pixel indices (row, col) (N, 2)."""
        step = self.size / crop_size
        ij = np.asarray(ij, np.float64)
        return np.stack([self.u0 + (ij[:, 1] + 0.5) * step, self.v0 + (ij[:, 0] + 0.5) * step], 1)


def mask_bounds(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """(u_min, u_max, v_min, v_max) pixel-edge bounds of a boolean mask, None if empty."""
    rows, cols = np.any(mask, axis=1), np.any(mask, axis=0)
    if not rows.any():
        return None
    v = np.nonzero(rows)[0]
    u = np.nonzero(cols)[0]
    return u[0] - 0.5, u[-1] + 0.5, v[0] - 0.5, v[-1] + 0.5


def stereo_boxes(mask_left: np.ndarray, mask_right: np.ndarray, margin: float = 1.25, min_size: float = 16.0,
                 shift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[CropBox, CropBox] | None:
    """Square boxes around an object's left and right masks sharing rows and size.

    The side is `margin` times the largest of the two masks' widths and their joint height;
    `shift` = (du_left, du_right, dv) moves the centres by fractions of the side (augmentation).
    Returns None when either mask is empty.
    """
    left, right = mask_bounds(mask_left), mask_bounds(mask_right)
    if left is None or right is None:
        return None
    v_min, v_max = min(left[2], right[2]), max(left[3], right[3])
    size = max(min_size, margin * max(left[1] - left[0], right[1] - right[0], v_max - v_min))
    v0 = 0.5 * (v_min + v_max) - 0.5 * size + shift[2] * size
    u_left = 0.5 * (left[0] + left[1]) - 0.5 * size + shift[0] * size
    u_right = 0.5 * (right[0] + right[1]) - 0.5 * size + shift[1] * size
    return CropBox(float(u_left), float(v0), float(size)), CropBox(float(u_right), float(v0), float(size))


def crop_image(image: np.ndarray, box: CropBox, crop_size: int, nearest: bool = False) -> np.ndarray:
    """Resample `image` (H, W[, C]) inside `box` to (S, S[, C]); outside the image is 0.

    Bilinear (after a blur matched to the downscaling) unless `nearest`.
    """
    scale = box.size / crop_size
    src = image
    if not nearest and scale > 1.0:
        src = cv2.GaussianBlur(image, (0, 0), sigmaX=0.5 * np.sqrt(scale**2 - 1))
    # Inverse map: crop (x, y) -> full (u0 + (x + 0.5) s - ..., ) in OpenCV pixel-centre coordinates.
    M = np.array([[scale, 0.0, box.u0 + 0.5 * scale], [0.0, scale, box.v0 + 0.5 * scale]])
    flags = (cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR) | cv2.WARP_INVERSE_MAP
    return cv2.warpAffine(src, M, (crop_size, crop_size), flags=flags, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def crop_window(objects: np.ndarray, size: tuple[int, int], rng: np.random.Generator,
                object_probability: float) -> tuple[int, int]:
    """Top-left (x0, y0) of a (W, H) = `size` window inside an (H', W') frame (`objects`: its object pixels), centred on a random
    object pixel (clipped to the frame) with probability `object_probability`, else uniform."""
    w, h = size
    frame_h, frame_w = objects.shape
    if w > frame_w or h > frame_h:
        raise ValueError(f"training crop {w}x{h} exceeds the {frame_w}x{frame_h} frame")
    ys, xs = np.nonzero(objects)
    if len(ys) and rng.random() < object_probability:
        k = rng.integers(len(ys))
        x0, y0 = int(xs[k]) - w // 2, int(ys[k]) - h // 2
    else:
        x0, y0 = int(rng.integers(frame_w - w + 1)), int(rng.integers(frame_h - h + 1))
    return int(np.clip(x0, 0, frame_w - w)), int(np.clip(y0, 0, frame_h - h))
