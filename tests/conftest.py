"""Shared test set-up: an isolated cache directory per test session."""
import os
import tempfile

_cache = tempfile.mkdtemp(prefix="tgrasp-test-cache-")
os.environ.setdefault("TGRASP_CACHE_DIR", _cache)
