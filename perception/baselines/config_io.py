"""JSON round trip and 'section.field=value' overrides for the baselines' dataclass configs.

Parsing is StereoPose's (strict: unknown keys and wrong types raise ValueError); this module
only makes it generic over the config class.
"""
from __future__ import annotations

import dataclasses
import json
from typing import TypeVar

from perception.stereopose.config import from_dict

T = TypeVar("T")


def config_to_json(config) -> str:
    """Indented JSON of a dataclass config."""
    return json.dumps(dataclasses.asdict(config), indent=2)


def config_from_dict(cls: type[T], data: dict) -> T:
    """Inverse of `dataclasses.asdict` for `cls`; unknown keys or wrong types raise ValueError."""
    return from_dict(cls, data, "config")


def config_from_json(cls: type[T], text: str) -> T:
    return config_from_dict(cls, json.loads(text))


def apply_overrides(config: T, overrides: list[str]) -> T:
    """A copy of `config` with 'section.field=JSON' overrides (e.g. 'train.lr=3e-4') applied."""
    data = dataclasses.asdict(config)
    for item in overrides:
        key, sep, raw = item.partition("=")
        path = key.strip().split(".")
        if not sep or len(path) != 2 or path[0] not in data or not isinstance(data[path[0]], dict) \
                or path[1] not in data[path[0]]:
            raise ValueError(f"override {item!r} must be 'section.field=value' with an existing field")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        data[path[0]][path[1]] = value
    return config_from_dict(type(config), data)
