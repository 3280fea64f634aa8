"""JSON output of the segmenter studies: NaN becomes null, files written atomically."""
from __future__ import annotations

import json
import math
from pathlib import Path

from common.atomic import atomic_write_text


def finite(value):
    """`value` with every NaN / infinity (nested in dicts and lists) replaced by None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def write_json(path: Path, result: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(finite(result), indent=1) + "\n")


def ap_line(name: str, ap: dict) -> str:
    """'name: AP a / AP50 b / AP75 c (n objects)'."""
    f = lambda v: "  n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:5.1f}"  # noqa: E731
    return f"{name:>8}: AP {f(ap['AP'])}  AP50 {f(ap['AP50'])}  AP75 {f(ap['AP75'])}  ({ap['objects']} objects)"
