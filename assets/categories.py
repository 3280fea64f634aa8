"""Category names, ids and splits (docs/design.md §nocs)."""
from __future__ import annotations

CATEGORIES: tuple[str, ...] = ("bottle", "cup", "mug")
"""Categories in id order: the category id is the index."""

SYMMETRIC: dict[str, bool] = {"bottle": True, "cup": True, "mug": False}
"""Whether any rotation about the canonical y axis leaves the category's shape unchanged."""

SPLITS: tuple[str, ...] = ("train", "test")
DEFAULT_COUNTS: dict[str, int] = {"train": 30, "test": 10}
"""Default number of procedural instances per category and split."""

GLASS_DENSITY = 2500.0
"""kg/m^3, soda-lime glass."""


def check_category(category: str) -> int:
    """Return the id of `category`, or raise ValueError naming the known ones."""
    if category not in CATEGORIES:
        raise ValueError(f"unknown category {category!r}; expected one of {', '.join(CATEGORIES)}")
    return CATEGORIES.index(category)


def check_split(split: str) -> str:
    """Return `split` if it is a procedural split, else raise ValueError."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {', '.join(SPLITS)}")
    return split
