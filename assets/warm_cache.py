"""Build the cached V-HACD collision meshes of every procedural instance ahead of use.

    python -m assets.warm_cache --splits train test --workers 2
    python -m assets.warm_cache --splits test --ship     # rewrite the shipped hulls (assets.shipped_hulls)

The first scene that drops an instance otherwise pays for its convex decomposition (seconds to
tens of seconds each); data generation over all train instances would spend its first minutes
on them one core at a time. Instances already in the cache are skipped (the cache is keyed by
mesh and V-HACD parameters, `assets.collision.cache_key`), and those whose hulls ship with the
package are copied from there. The benchmark calls `warm` for the instances its scenes draw from.
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import dataclass

from tqdm import tqdm

from assets.categories import CATEGORIES, DEFAULT_COUNTS
from assets.cache import cache_dir
from assets.collision import COLLISION_FACE_BUDGET, VhacdParams, collision_mesh
from assets.instance import instance_name, make_asset
from assets.shipped_hulls import SHIPPED_HULLS, fingerprint, shipped_names, write_archive
from common.workers import ordered_map


@dataclass(frozen=True)
class WarmReport:
    """What `warm` found: hulls decomposed now, shipped with the package, already cached."""

    built: int
    shipped: int
    cached: int
    seconds: float

    def line(self) -> str:
        total = self.built + self.shipped + self.cached
        return (f"{total} collision meshes ready ({self.built} built, {self.shipped} shipped, "
                f"{self.cached} cached) in {self.seconds:.0f} s")


def build(item: tuple[str, str, int]) -> bool:
    """Build (or find) the collision mesh of instance (category, split, index); True unless it was decomposed now."""
    return collision_mesh(make_asset(*item)).cache_hit


def available(item: tuple[str, str, int], shipped: set[str]) -> str | None:
    """'cached' or 'shipped' when instance `item` needs no decomposition, judged by name alone
    (no mesh is generated; `collision_mesh` still checks the exact key and geometry on use, and
    decomposes then if they differ), else None."""
    name = instance_name(*item)
    if any(cache_dir("vhacd").glob(f"{name}-*.obj")):
        return "cached"
    return "shipped" if name in shipped else None


def instances(categories, split: str) -> list[tuple[str, str, int]]:
    """(category, split, index) of every procedural instance a scene of these categories may draw."""
    return [(c, split, i) for c in categories for i in range(DEFAULT_COUNTS[split])]


def warm(items: list[tuple[str, str, int]], workers: int = 1, progress: bool = True) -> WarmReport:
    """Make sure every instance in `items` has its collision mesh cached or shipped: the others are
    decomposed now on `workers` processes, with a progress bar unless `progress` is False."""
    start = time.perf_counter()
    shipped = shipped_names()
    found = {item: available(item, shipped) for item in items}
    missing = [item for item, source in found.items() if source is None]
    if missing:
        with tqdm(total=len(missing), desc="collision hulls (once per machine)", unit="instance",
                  disable=not progress) as bar:
            for _ in ordered_map(build, missing, workers=min(workers, len(missing))):
                bar.update(1)
    sources = list(found.values())
    return WarmReport(built=len(missing), shipped=sources.count("shipped"), cached=sources.count("cached"),
                      seconds=time.perf_counter() - start)


def ship(items: list[tuple[str, str, int]]) -> str:
    """Write the cached hulls of `items` (made first where missing) to the shipped archive."""
    entries = {}
    for item in items:
        asset = make_asset(*item)
        mesh = collision_mesh(asset)
        entries[asset.name] = (mesh.path.read_text(), fingerprint(asset.vertices, asset.faces))
    path = write_archive(entries, dataclasses.asdict(VhacdParams()), COLLISION_FACE_BUDGET)
    return f"wrote {len(entries)} hulls to {path} ({path.stat().st_size / 1e6:.2f} MB)"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--splits", nargs="+", default=["train", "test"], choices=sorted(DEFAULT_COUNTS))
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ship", action="store_true", help=f"then write these hulls to {SHIPPED_HULLS.name}")
    args = parser.parse_args(argv)
    items = [item for s in args.splits for item in instances(args.categories, s)]
    print(warm(items, workers=args.workers).line())
    if args.ship:
        print(ship(items))


if __name__ == "__main__":
    main()
