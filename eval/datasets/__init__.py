"""Recorded datasets as benchmark scenes: frames read into the env's observation and info dicts.

- `eval.datasets.tod`: the TOD layout (KeyPose's real stereo data; `envs.export_tod` writes ours in it)
- `eval.datasets.alignment`: TOD mesh frames -> our canonical frame, and the command that writes the table
- `eval.datasets.pbtxt`, `eval.datasets.exr`, `eval.datasets.tod_objects`: the file formats

`open_dataset("tod:PATH", categories)` is what `eval.benchmark --dataset tod:PATH` runs on.
"""
from __future__ import annotations

import functools
from pathlib import Path

KINDS = ("tod",)


def parse_spec(spec: str) -> tuple[str, Path]:
    """("tod", PATH) of "tod:PATH"; ValueError naming the spec otherwise."""
    kind, sep, path = str(spec).partition(":")
    if not sep or kind not in KINDS or not path:
        raise ValueError(f"--dataset {spec!r}: expected KIND:PATH with KIND one of {', '.join(KINDS)} (e.g. tod:data/tod)")
    return kind, Path(path)


@functools.lru_cache(maxsize=8)
def open_dataset(spec: str, categories: tuple[str, ...]):
    """The dataset of `spec` restricted to `categories` (cached per process: listing is read once).
    Has `len()`, `name(index)` (the records' scene id) and `read(index) -> (obs dict, info dict)`."""
    from eval.datasets.tod import TodDataset

    kind, path = parse_spec(spec)
    return TodDataset(path, tuple(categories))
