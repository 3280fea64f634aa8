"""Solver overrides on the command line: `--solver FIELD=VALUE` pairs parsed into SolverConfig fields."""
from __future__ import annotations

import json
from dataclasses import fields

from perception.stereopose.solver_types import SolverConfig


def parse_overrides(items: list[str]) -> dict:
    """['field=json', ...] -> {field: value}; a ValueError names an unknown SolverConfig field."""
    known = {f.name for f in fields(SolverConfig)}
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or name not in known:
            raise ValueError(f"solver override {item!r} must be FIELD=VALUE with FIELD one of {sorted(known)}")
        try:
            out[name] = json.loads(text)
        except json.JSONDecodeError:
            out[name] = text
    return out
