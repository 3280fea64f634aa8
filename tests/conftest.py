"""Shared test set-up: a cache directory of the tests' own (V-HACD hulls, backend probe).

It persists between local runs (under .cache/, ignored by git) so repeated runs skip the
decompositions; tests that need a cold cache point TGRASP_CACHE_DIR at a temporary directory.
"""
import os
from pathlib import Path

os.environ.setdefault("TGRASP_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".cache" / "tests"))
