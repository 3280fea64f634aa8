"""Depth images in OpenEXR files with a `D` channel (metres), as the TOD dataset stores them.

OpenCV's EXR reader only knows R/G/B/Y/Z channels, so the `openexr` package reads them.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

DEPTH_CHANNEL = "D"


class ExrError(ValueError):
    """An EXR file that is missing, unreadable or has no depth channel; names the file."""


def read_depth(path: str | Path, channel: str = DEPTH_CHANNEL) -> np.ndarray:
    """(H, W) float32 depth in metres from `path`'s `channel` (half or float storage)."""
    import OpenEXR

    path = Path(path)
    if not path.is_file():
        raise ExrError(f"{path}: missing")
    try:
        with OpenEXR.File(str(path)) as exr:
            channels = exr.channels()
            if channel not in channels:
                raise ExrError(f"{path}: no '{channel}' channel (has {', '.join(sorted(channels)) or 'none'})")
            pixels = np.asarray(channels[channel].pixels)
    except ExrError:
        raise
    except Exception as err:  # the bindings raise RuntimeError or OSError variants on damaged files
        raise ExrError(f"{path}: not a readable OpenEXR file ({type(err).__name__}: {err})") from None
    if pixels.ndim != 2:
        raise ExrError(f"{path}: channel '{channel}' has shape {pixels.shape}, expected (H, W)")
    return pixels.astype(np.float32, copy=False)
