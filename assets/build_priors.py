"""Recompute the shipped shape priors: `python -m assets.build_priors [--out PATH]`."""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from assets.categories import CATEGORIES, DEFAULT_COUNTS
from assets.priors import PRIORS_PATH, compute_prior


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=PRIORS_PATH)
    parser.add_argument("--instances", type=int, default=DEFAULT_COUNTS["train"])
    args = parser.parse_args()
    priors = {}
    for category in CATEGORIES:
        start = time.perf_counter()
        priors[category] = compute_prior(category, args.instances)
        print(f"{category}: prior from {args.instances} train instances in {time.perf_counter() - start:.1f} s")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **priors)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
