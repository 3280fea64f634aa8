"""Procedural generators, one module per category.

Each module exposes `sample_params(rng) -> dict` (JSON-serialisable floats, metres) and
`build(params) -> Shape`, the solid in its natural frame: standing on y = 0, axis of revolution
along +y through x = z = 0, a mug's handle toward +x. `build` raises ValueError for parameter
sets that give an invalid solid; callers then draw again from the same generator stream.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Shape:
    """A closed triangle mesh with a part label per face (0 = body, 1 = handle)."""

    vertices: np.ndarray
    faces: np.ndarray
    part_labels: np.ndarray


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """One float from U[lo, hi), rounded to 0.1 mm / 1e-4 so params print and hash stably."""
    return round(float(rng.uniform(lo, hi)), 6)
