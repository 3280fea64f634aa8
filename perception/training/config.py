"""The base of every model's training config: the shared schedule, strict JSON round trip,
'section.field=value' overrides and presets.

    @dataclass
    class MyConfig(RunConfig, model=MyModelConfig, train=partial(TrainConfig, steps=3000)):
        pass                                           # fields: name, train, model

    cfg = apply_overrides(MyConfig(), ["train.lr=3e-4", "model.width=32"])
    same = MyConfig.from_json(cfg.to_json())

A model's config declares only its own sections (class keywords, see `RunConfig`) and its own
train fields (by subclassing `TrainConfig`); `from_dict` fills missing keys from the config
class's defaults, so a nested section keeps its model's default values rather than `TrainConfig`'s.
"""
from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from functools import partial
from typing import Callable, TypeVar

C = TypeVar("C")


@dataclass
class TrainConfig:
    """Optimisation schedule shared by every network: Adam with step decay, logging, checkpoints."""

    batch_size: int = 32
    """Samples per step."""
    lr: float = 1e-4
    """Adam learning rate."""
    lr_milestones: tuple[float, ...] = (0.6, 0.85)
    """Fractions of the total steps at which the learning rate is multiplied by `lr_gamma`."""
    lr_gamma: float = 0.3
    """Step-decay factor."""
    steps: int = 40000
    """Total optimisation steps (overridden by --steps / --epochs)."""
    grad_clip: float = 10.0
    """Max global gradient norm (0 = no clipping)."""
    log_every: int = 20
    """Steps between loss-log lines (means over the interval)."""
    checkpoint_every: int = 1000
    """Steps between checkpoints and loss-curve plots (a kill -9 loses at most this many steps)."""
    snapshot_every: int = 0
    """Steps between kept copies of the checkpoint under snapshots/ (0: none)."""
    val_every: int = 1000
    """Steps between validation passes when --val-data is given."""
    val_batches: int = 10
    """Batches per validation pass."""
    workers: int = 1
    """DataLoader worker processes."""


@dataclass
class ImageDataConfig:
    """Input normalisation and loader settings every image network shares (a model's data
    section extends it with its augmentation and filters)."""

    rgb_mean: tuple[float, float, float] = (0.485, 0.456, 0.406)
    """Per-channel mean subtracted from RGB in [0, 1]."""
    rgb_std: tuple[float, float, float] = (0.229, 0.224, 0.225)
    """Per-channel std dividing RGB in [0, 1]."""
    jitter_noise: float = 0.01
    """Std of per-pixel Gaussian RGB noise for training (RGB in [0, 1])."""
    shards_in_memory: int = 2
    """Shards decoded and mixed together by one loader worker (memory vs. shuffle quality)."""


@dataclass
class RunConfig:
    """Base of a model's whole config: the preset name and the schedule, with JSON round trip.

    A subclass names its sections as class keywords, each a dataclass (or a partial of one, to
    change its defaults), and they become fields in that order after `name`:

        @dataclass
        class SPDConfig(RunConfig, model=SPDModelConfig, loss=SPDLossConfig, data=SPDDataConfig):
            ...

    By convention `model` is the network shape, `loss` the loss weights, `data` the loader's
    normalisation and augmentation, and `train` (default `TrainConfig`) the optimisation schedule.
    """

    name: str = "paper"
    """Preset the config started from."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Optimisation schedule."""

    def __init_subclass__(cls, **sections: Callable[[], object]) -> None:
        """Declare each keyword as a field `name: dataclass = field(default_factory=factory)`."""
        super().__init_subclass__()
        annotations = dict(cls.__dict__.get("__annotations__", {}))
        for name, factory in sections.items():
            kind = factory.func if isinstance(factory, partial) else factory
            if not dataclasses.is_dataclass(kind):
                raise TypeError(f"{cls.__name__}: section {name!r} must be a dataclass or a partial of one, got {kind!r}")
            annotations[name] = kind
            setattr(cls, name, field(default_factory=factory))
        cls.__annotations__ = annotations

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return config_to_json(self)

    @classmethod
    def from_dict(cls: type[C], data: dict) -> C:
        """Inverse of `to_dict`; unknown keys or wrong types raise ValueError, missing keys take defaults."""
        return from_dict(cls, data, "config")

    @classmethod
    def from_json(cls: type[C], text: str) -> C:
        return from_dict(cls, json.loads(text), "config")


def config_to_json(config) -> str:
    """Indented JSON of a dataclass config."""
    return json.dumps(dataclasses.asdict(config), indent=2)


def config_from_json(cls: type[C], text: str) -> C:
    """`cls` from JSON text (see `from_dict`)."""
    return from_dict(cls, json.loads(text), "config")


def from_dict(cls: type[C], data: dict, where: str = "config", defaults=None) -> C:
    """A `cls` instance from a dict as `dataclasses.asdict` writes it.

    Missing keys take `defaults`' values (default: `cls()`), so nested sections keep their parent's
    defaults; unknown keys and wrong types raise ValueError naming the dotted field path.
    """
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected an object, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}; known: {sorted(names)}")
    defaults = cls() if defaults is None else defaults
    values = {}
    for name, value in data.items():
        kind = hints[name]
        if dataclasses.is_dataclass(kind):
            values[name] = from_dict(kind, value, f"{where}.{name}", _nested_default(defaults, name, kind))
        else:
            values[name] = _coerce(kind, value, f"{where}.{name}")
    return dataclasses.replace(defaults, **values)


def _nested_default(parent, name: str, kind: type):
    default = getattr(parent, name)
    return default if isinstance(default, kind) else kind()


def _coerce(kind, value, where: str):
    origin = typing.get_origin(kind)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{where}: expected a list, got {value!r}")
        item = typing.get_args(kind)[0]
        return tuple(_coerce(item, v, where) for v in value)
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true/false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where}: expected an integer, got {value!r}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {value!r}")
        return value
    raise TypeError(f"{where}: unsupported field type {kind}")


def apply_overrides(config: C, overrides: list[str]) -> C:
    """A copy of `config` with 'section.field=JSON' overrides (e.g. 'train.lr=3e-4') applied; a value
    that is not JSON is taken as a string (model.valid_mask=hard). ValueError for an unknown field."""
    data = dataclasses.asdict(config)
    for item in overrides:
        key, sep, raw = item.partition("=")
        path = key.strip().split(".")
        if not sep or len(path) != 2 or not isinstance(data.get(path[0]), dict) or path[1] not in data[path[0]]:
            raise ValueError(f"override {item!r} must be 'section.field=value' with an existing field")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        data[path[0]][path[1]] = value
    return from_dict(type(config), data, "config")


def preset(presets: dict[str, Callable[[], C]], name: str, what: str) -> C:
    """A fresh preset `name` of `presets`; ValueError listing the known names otherwise."""
    if name not in presets:
        raise ValueError(f"unknown {what} {name!r}; expected one of {', '.join(presets)}")
    return presets[name]()
