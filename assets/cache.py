"""The on-disk cache directory for derived geometry (collision hulls, exported meshes)."""
from __future__ import annotations

import os
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    """`$TGRASP_CACHE_DIR` (default `~/.cache/transparent-grasp`) joined with `parts`, created."""
    root = Path(os.environ.get("TGRASP_CACHE_DIR", Path.home() / ".cache" / "transparent-grasp"))
    path = root.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path
