"""Checks of TransparentGraspEnv's constructor arguments: each bad value is a ValueError that names
the argument and its allowed range, raised when the env is built (never later, at reset)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

from assets import CATEGORIES, check_category

SPLITS = ("train", "test")
RENDER_BACKENDS = ("auto", "cuda", "llvm", "scalar")
IMAGE_SIDE = (16, 8192)
"""Allowed image width and height (px)."""
BASELINE_M = (0.005, 0.5)
"""Allowed stereo baseline (m): from a phone's stereo pair to a wide tabletop rig."""
MAX_OBJECTS = (1, 255)
"""Allowed `max_objects` (instance masks are uint8: slot 255 is the last one)."""
MASK_NOISE_PX = (0, 64)
MASK_SOURCES = ("gt", "learned")
"""Where the observation's instance masks and categories come from: the renderer, or the trained
segmenter run on the rendered RGB views (`envs.segmenter`)."""


@dataclass(frozen=True)
class EnvArguments:
    """The env's arguments, checked and normalised."""

    categories: tuple[str, ...]
    split: str
    num_objects: tuple[int, int]
    width: int
    height: int
    fx: float
    baseline: float
    max_objects: int
    mask_noise_px: int


def integer(name: str, value, low: int, high: int | None = None) -> int:
    """`value` as an int in [low, high]; ValueError naming `name` for a non-integer or one outside."""
    bound = f">= {low}" if high is None else f"in [{low}, {high}]"
    if isinstance(value, bool) or not isinstance(value, (Integral, Real)) or not math.isfinite(value) \
            or int(value) != value or value < low or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


def real(name: str, value, low: float, high: float) -> float:
    """`value` as a finite float in [low, high]; ValueError naming `name` otherwise."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) \
            or not low <= value <= high:
        raise ValueError(f"{name} must be a finite number in [{low}, {high}], got {value!r}")
    return float(value)


def flag(name: str, value) -> bool:
    """`value` if it is a bool (numpy's included); ValueError naming `name` otherwise."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_env_arguments(categories, split, num_objects, image_size, fx, baseline, max_objects,
                        mask_noise_px) -> EnvArguments:
    """Validate and normalise the env's scene and camera arguments (see the env's docstring)."""
    if isinstance(categories, str):
        categories = (categories,)
    if not hasattr(categories, "__iter__") or not all(isinstance(c, str) for c in categories):
        raise ValueError(f"categories must be a list of names from {', '.join(CATEGORIES)}, got {categories!r}")
    categories = tuple(categories)
    if not categories:
        raise ValueError(f"categories must name at least one of {', '.join(CATEGORIES)}, got none")
    for category in categories:
        check_category(category)
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    max_objects = integer("max_objects", max_objects, *MAX_OBJECTS)
    bounds = (num_objects, num_objects) if not hasattr(num_objects, "__len__") else tuple(num_objects)
    if len(bounds) != 2:
        raise ValueError(f"num_objects must be an integer or [lo, hi], got {num_objects!r}")
    lo = integer("num_objects", bounds[0], 1, max_objects)
    hi = integer("num_objects", bounds[1], 1, max_objects)
    if lo > hi:
        raise ValueError(f"num_objects [lo, hi] needs lo <= hi, got {list(bounds)}")
    size = tuple(image_size) if hasattr(image_size, "__len__") else (image_size,)
    if len(size) != 2:
        raise ValueError(f"image_size must be [W, H], got {image_size!r}")
    width = integer("image_size width", size[0], *IMAGE_SIDE)
    height = integer("image_size height", size[1], *IMAGE_SIDE)
    focal = 600.0 * width / 640 if fx is None else real("fx", fx, 1.0, 100.0 * width)
    return EnvArguments(categories, split, (lo, hi), width, height, focal,
                        real("baseline", baseline, *BASELINE_M), max_objects,
                        integer("mask_noise_px", mask_noise_px, *MASK_NOISE_PX))


def mask_source(masks, mask_noise_px: int = 0) -> str:
    """`masks` when it names a mask source (`MASK_SOURCES`); ValueError naming `masks` otherwise, or
    when `mask_noise_px` > 0 (it perturbs the renderer's masks) is asked of the learned ones."""
    if not isinstance(masks, str) or masks not in MASK_SOURCES:
        raise ValueError(f"masks must be one of {', '.join(map(repr, MASK_SOURCES))}, got {masks!r}")
    if masks == "learned" and mask_noise_px:
        raise ValueError(f"mask_noise_px perturbs the renderer's masks and needs masks='gt', "
                         f"got masks='learned' with mask_noise_px={mask_noise_px}")
    return masks
