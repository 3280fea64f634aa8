"""Textures for the table, the backdrop and the environment, and the IR dot pattern.

Procedural kinds (wood, marble, checker, stripes, tiles, fabric, noise) are pure functions of a
seed; photographic kinds come from images that matplotlib ships in its sample data (a portrait
photograph, a product photograph, and two terrain elevation maps rendered with colour maps),
so nothing is downloaded. All textures are (size, size, 3) float32 sRGB in [0, 1].
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

PROCEDURAL = ("wood", "marble", "checker", "stripes", "tiles", "fabric", "noise")
PHOTOS = ("photo_portrait", "photo_product", "terrain_dem", "terrain_bathymetry")
KINDS = PROCEDURAL + PHOTOS


@dataclass(frozen=True)
class TextureSpec:
    """A texture as a pure function of its fields."""

    kind: str
    seed: int
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Per-channel multiplier applied after generation."""
    brightness: float = 1.0


def value_noise(rng: np.random.Generator, size: int, octaves: int = 5, base: int = 4) -> np.ndarray:
    """(size, size) fractal value noise in [0, 1]: bicubic-upsampled random grids, 1/2 per octave."""
    out = np.zeros((size, size), np.float32)
    amplitude, total = 1.0, 0.0
    for k in range(octaves):
        cells = base * 2**k
        grid = rng.random((cells, cells)).astype(np.float32)
        out += amplitude * cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
        total += amplitude
        amplitude *= 0.5
    out /= total
    return (out - out.min()) / max(float(np.ptp(out)), 1e-6)


def _palette(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random colours (n, 3) in [0.05, 0.95]."""
    return rng.uniform(0.05, 0.95, (n, 3)).astype(np.float32)


def _mix(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    return a[None, None] * (1 - t[..., None]) + b[None, None] * t[..., None]


def procedural(kind: str, rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, size, 3) float32 procedural texture of `kind`."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float32) / size
    noise = value_noise(rng, size)
    if kind == "wood":
        light = np.array([0.75, 0.55, 0.35]) * rng.uniform(0.7, 1.1)
        dark = light * rng.uniform(0.45, 0.7)
        rings = np.sin(2 * np.pi * (rng.uniform(8, 25) * (y + 0.15 * noise) + 3 * noise)) * 0.5 + 0.5
        return _mix(light, dark, rings**2)
    if kind == "marble":
        a, b = _palette(rng, 2)
        veins = np.abs(np.sin(2 * np.pi * (rng.uniform(2, 6) * (x + y) + 4 * noise)))
        return _mix(a * 0.3 + 0.7, b, 1 - veins**0.3)
    if kind == "checker":
        a, b = _palette(rng, 2)
        n = rng.integers(4, 16)
        t = ((np.floor(x * n) + np.floor(y * n)) % 2).astype(np.float32)
        return _mix(a, b, t) * (0.9 + 0.1 * noise[..., None])
    if kind == "stripes":
        a, b = _palette(rng, 2)
        angle = rng.uniform(0, np.pi)
        t = (np.sin(2 * np.pi * rng.uniform(5, 30) * (np.cos(angle) * x + np.sin(angle) * y)) > 0).astype(np.float32)
        return _mix(a, b, t) * (0.9 + 0.1 * noise[..., None])
    if kind == "tiles":
        tile, grout = _palette(rng, 2)
        n = rng.integers(3, 10)
        fx, fy = (x * n) % 1, (y * n) % 1
        line = ((fx < 0.05) | (fy < 0.05)).astype(np.float32)
        return _mix(tile, grout * 0.6, line) * (0.9 + 0.1 * noise[..., None])
    if kind == "fabric":
        a, b = _palette(rng, 2)
        n = rng.uniform(40, 120)
        weave = 0.5 + 0.25 * (np.sin(2 * np.pi * n * x) + np.sin(2 * np.pi * n * y))
        return _mix(a, b, np.clip(0.6 * weave + 0.4 * noise, 0, 1))
    if kind == "noise":
        a, b = _palette(rng, 2)
        return _mix(a, b, noise)
    raise ValueError(f"unknown procedural texture {kind!r}; expected one of {PROCEDURAL}")


@lru_cache(maxsize=None)
def _photo(kind: str) -> np.ndarray:
    """The raw photographic image of `kind` as float32 sRGB (H, W, 3)."""
    import matplotlib
    import matplotlib.pyplot as plt

    data = os.path.join(matplotlib.get_data_path(), "sample_data")
    if kind == "photo_portrait":
        img = plt.imread(os.path.join(data, "grace_hopper.jpg")).astype(np.float32) / 255.0
    elif kind == "photo_product":
        img = plt.imread(os.path.join(data, "Minduka_Present_Blue_Pack.png"))[..., :3].astype(np.float32)
    elif kind in ("terrain_dem", "terrain_bathymetry"):
        name, key, cmap = (("jacksboro_fault_dem.npz", "elevation", "gist_earth") if kind == "terrain_dem"
                           else ("topobathy.npz", "topo", "terrain"))
        with np.load(os.path.join(data, name)) as z:
            elevation = z[key].astype(np.float32)
        elevation = (elevation - elevation.min()) / max(float(np.ptp(elevation)), 1e-6)
        img = plt.get_cmap(cmap)(elevation)[..., :3].astype(np.float32)
    else:
        raise ValueError(f"unknown photo texture {kind!r}; expected one of {PHOTOS}")
    return np.ascontiguousarray(img)


def photo(kind: str, rng: np.random.Generator, size: int) -> np.ndarray:
    """A random square crop of photo `kind`, possibly flipped, resized to (size, size, 3)."""
    img = _photo(kind)
    h, w = img.shape[:2]
    side = int(min(h, w) * rng.uniform(0.5, 1.0))
    y0, x0 = rng.integers(0, h - side + 1), rng.integers(0, w - side + 1)
    crop = img[y0:y0 + side, x0:x0 + side]
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    return cv2.resize(np.ascontiguousarray(crop), (size, size), interpolation=cv2.INTER_AREA)


def make_texture(spec: TextureSpec, size: int = 512) -> np.ndarray:
    """(size, size, 3) float32 sRGB texture in [0, 1] for `spec`."""
    rng = np.random.default_rng(spec.seed)
    if spec.kind in PROCEDURAL:
        img = procedural(spec.kind, rng, size)
    elif spec.kind in PHOTOS:
        img = photo(spec.kind, rng, size)
    else:
        raise ValueError(f"unknown texture kind {spec.kind!r}; expected one of {KINDS}")
    img = img * np.asarray(spec.tint, np.float32)[None, None] * spec.brightness
    return np.clip(img, 0.0, 1.0).astype(np.float32)


def srgb_to_linear(img: np.ndarray) -> np.ndarray:
    """sRGB-encoded [0, 1] -> linear radiance values."""
    img = np.asarray(img, np.float32)
    return np.where(img <= 0.04045, img / 12.92, ((img + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb8(img: np.ndarray) -> np.ndarray:
    """Linear values -> sRGB uint8 (clipped)."""
    img = np.clip(np.asarray(img, np.float32), 0.0, 1.0)
    out = np.where(img <= 0.0031308, img * 12.92, 1.055 * img ** (1 / 2.4) - 0.055)
    return np.round(out * 255.0).astype(np.uint8)


def dot_pattern(seed: int, width: int = 1280, height: int = 960, dots: int = 30000,
                sigma: float = 0.8) -> np.ndarray:
    """(height, width) float32 IR projector pattern: random Gaussian dots on black, peak 1."""
    rng = np.random.default_rng(seed)
    img = np.zeros((height, width), np.float32)
    xs, ys = rng.integers(0, width, dots), rng.integers(0, height, dots)
    img[ys, xs] = rng.uniform(0.6, 1.0, dots).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), sigma)
    return img / max(float(img.max()), 1e-6)
