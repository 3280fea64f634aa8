"""Build the cached V-HACD collision meshes of every procedural instance ahead of use.

    python -m assets.warm_cache --splits train test --workers 2

The first scene that drops an instance otherwise pays for its convex decomposition (seconds to
tens of seconds each); data generation over all train instances would spend its first minutes
on them one core at a time. Instances already in the cache are skipped (the cache is keyed by
mesh and V-HACD parameters, `assets.collision.cache_key`).
"""
from __future__ import annotations

import argparse
import time

from assets.categories import CATEGORIES, DEFAULT_COUNTS
from assets.collision import collision_mesh
from assets.instance import make_asset
from common.workers import ordered_map


def build(item: tuple[str, str, int]) -> bool:
    """Build (or find cached) the collision mesh of instance (category, split, index); True if it was cached."""
    return collision_mesh(make_asset(*item)).cache_hit


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--splits", nargs="+", default=["train", "test"], choices=sorted(DEFAULT_COUNTS))
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    items = [(c, s, i) for s in args.splits for c in args.categories for i in range(DEFAULT_COUNTS[s])]
    start = time.perf_counter()
    cached = sum(ordered_map(build, items, workers=args.workers))
    print(f"{len(items)} collision meshes ready ({len(items) - cached} built, {cached} cached) "
          f"in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
