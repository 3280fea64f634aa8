"""Atomic file writes: a reader (or a run killed mid-write) never sees a partial file.

Lives in `common`, below every other package, so all of them use the one helper.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call `write(tmp)` on a temporary sibling of `path`, then rename it over `path`.

    On failure `path` is left as it was, and an OSError (a full disk, say) names `path`
    ("[Errno 28] No space left on device: 'out/metrics.json'")."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        raise naming(err, path) from None
    finally:
        tmp.unlink(missing_ok=True)
    return path


def naming(err: OSError, path: str | Path) -> OSError:
    """`err` as an OSError of the same type whose message names `path` (itself when it does)."""
    if err.filename is not None and str(err.filename) == str(path):
        return err
    if err.errno is None:
        return OSError(f"{path}: {err}")
    return type(err)(err.errno, err.strerror, str(path))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write `text` to `path` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def atomic_savefig(fig, path: str | Path, **savefig_kwargs) -> Path:
    """Save a matplotlib figure to `path` atomically, in the format its suffix names (".png")."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, **savefig_kwargs))
