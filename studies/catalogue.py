"""The catalogue of procedural instances: names, extents, NOCS scale, mass, generation time.

`python -m studies.catalogue [--out catalogue.json]` prints per-category counts and size ranges.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from assets.categories import CATEGORIES, DEFAULT_COUNTS, SPLITS
from assets.instance import make_asset


def catalogue(counts: dict[str, int] = DEFAULT_COUNTS, categories=CATEGORIES) -> list[dict]:
    """One entry per instance: name, category, split, index, extents (m), nocs_scale (m), mass (kg)."""
    rows = []
    for category in categories:
        for split in SPLITS:
            for index in range(counts[split]):
                start = time.perf_counter()
                asset = make_asset(category, split, index)
                rows.append({
                    "name": asset.name, "category": category, "split": split, "index": index,
                    "extents": [round(float(e), 6) for e in asset.extents],
                    "nocs_scale": round(asset.nocs_scale, 6), "mass": round(asset.mass, 5),
                    "faces": int(len(asset.faces)), "seconds": time.perf_counter() - start,
                })
    return rows


def summarize(rows: list[dict]) -> str:
    """A per-category, per-split table of counts, size ranges (cm) and mean generation time."""
    lines = [f"{'category':8} {'split':5} {'n':>3}  {'height cm':>11}  {'width cm':>11}  {'depth cm':>11}"
             f"  {'mass g':>9}  {'ms/inst':>7}"]
    for category in CATEGORIES:
        for split in SPLITS:
            sel = [r for r in rows if r["category"] == category and r["split"] == split]
            if not sel:
                continue
            ext = np.array([r["extents"] for r in sel]) * 100
            mass = np.array([r["mass"] for r in sel]) * 1000
            rng = lambda a: f"{a.min():5.1f}-{a.max():5.1f}"  # noqa: E731
            lines.append(f"{category:8} {split:5} {len(sel):3d}  {rng(ext[:, 1]):>11}  {rng(ext[:, 0]):>11}  "
                         f"{rng(ext[:, 2]):>11}  {rng(mass):>9}  {1e3 * np.mean([r['seconds'] for r in sel]):7.1f}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", type=int, default=DEFAULT_COUNTS["train"])
    parser.add_argument("--test", type=int, default=DEFAULT_COUNTS["test"])
    parser.add_argument("--out", type=Path, help="write the catalogue as JSON here")
    args = parser.parse_args()
    rows = catalogue({"train": args.train, "test": args.test})
    print(summarize(rows))
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
