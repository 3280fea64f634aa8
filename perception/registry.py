"""Estimator registry: built-in names, "package.module:factory" strings, and plug-ins published
under the entry-point group `transparent_grasp.estimators`."""
from __future__ import annotations

import importlib
import re
from importlib.metadata import entry_points
from typing import Callable

from perception.api import EstimatorLike

ENTRY_POINT_GROUP = "transparent_grasp.estimators"

BUILTIN: dict[str, str] = {
    "oracle": "perception.oracle:OracleEstimator",
    "spd_completed": "perception.baselines.spd.estimator:spd_completed",
    "spd_raw": "perception.baselines.spd.estimator:spd_raw",
    "spd_gtdepth": "perception.baselines.spd.estimator:spd_gtdepth",
    "sgpa_completed": "perception.baselines.sgpa.estimator:sgpa_completed",
    "sgpa_raw": "perception.baselines.sgpa.estimator:sgpa_raw",
    "sgpa_gtdepth": "perception.baselines.sgpa.estimator:sgpa_gtdepth",
    "keypose": "perception.baselines.keypose.estimator:keypose",
    "stereopose": "perception.stereopose.estimator:StereoPoseEstimator",
    "stereopose_umeyama": "perception.stereopose.estimator:stereopose_umeyama",
    "stereopose_noback": "perception.stereopose.estimator:stereopose_noback",
    "stereopose_refined": "perception.stereopose.estimator:stereopose_refined",
}
"""Built-in estimator names and the factories they resolve to (imported lazily)."""

NOISY_ORACLE = re.compile(r"oracle_([0-9.]+)mm_([0-9.]+)deg")
"""`oracle_<mm>mm_<deg>deg`: the oracle with translation / rotation noise of exactly that size."""


def _load(target: str) -> Callable[..., EstimatorLike]:
    module_name, _, attr = target.partition(":")
    if not module_name or not attr:
        raise ValueError(f"estimator spec {target!r} is not of the form 'package.module:factory'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"estimator spec {target!r}: cannot import {module_name!r} ({err})") from err
    try:
        return getattr(module, attr)
    except AttributeError as err:
        raise ValueError(f"estimator spec {target!r}: {module_name!r} has no attribute {attr!r}") from err


def _plugins() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def list_estimators() -> list[str]:
    """Names accepted by `make_estimator`: built-ins first, then installed plug-ins."""
    return list(BUILTIN) + ["oracle_<mm>mm_<deg>deg"] + sorted(n for n in _plugins() if n not in BUILTIN)


def make_estimator(spec: str, **kwargs) -> EstimatorLike:
    """Create an estimator from a built-in name, `oracle_<mm>mm_<deg>deg`, a plug-in name or a
    "module:factory" string."""
    noisy = NOISY_ORACLE.fullmatch(spec)
    if noisy:
        from perception.oracle import OracleEstimator

        return OracleEstimator(translation_noise_m=float(noisy[1]) / 1000, rotation_noise_deg=float(noisy[2]),
                               **kwargs)
    if spec in BUILTIN:
        factory = _load(BUILTIN[spec])
    elif ":" in spec:
        factory = _load(spec)
    else:
        plugins = _plugins()
        if spec not in plugins:
            raise ValueError(f"unknown estimator {spec!r}; known: {', '.join(list_estimators())} "
                             "(or give 'package.module:factory')")
        factory = plugins[spec].load()
    estimator = factory(**kwargs)
    check_estimator(estimator, spec)
    return estimator


def check_estimator(estimator: object, spec: str = "estimator") -> None:
    """TypeError unless `estimator` has a non-empty string `name` and a callable `estimate`
    (a `PoseEstimator` subclass, or any object of that shape: see `EstimatorLike`)."""
    if not isinstance(estimator, EstimatorLike) or not callable(getattr(estimator, "estimate", None)):
        raise TypeError(f"{spec!r} made a {type(estimator).__name__}, which has no `name` and `estimate(obs)`: "
                        "not an estimator (see perception.EstimatorLike)")
    if not isinstance(estimator.name, str) or not estimator.name:
        raise TypeError(f"{spec!r} made an estimator whose name is {estimator.name!r}; expected a non-empty string")
