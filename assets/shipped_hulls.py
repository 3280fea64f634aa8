"""V-HACD hulls shipped with the package (the test instances'), so a fresh machine skips their
decomposition.

`assets/data/vhacd_hulls.npz` holds, per instance name, the OBJ text `collision_mesh` would cache
and the fingerprint of the geometry it was made from; `params` holds the decomposition
parameters and face budget (JSON). `shipped_obj` returns an entry only for the same parameters
and a geometry whose fingerprint matches (vertex and face counts exactly, coordinate sums and
sums of squares to 1e-9: the last-bit differences of another CPU's maths library pass, a changed
generator does not). Built by `python -m assets.warm_cache --splits test --ship`.
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

SHIPPED_HULLS = Path(__file__).resolve().parent / "data" / "vhacd_hulls.npz"


def fingerprint(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(8,) float64: vertex count, face count, per-axis coordinate sums and sums of squares."""
    v = np.asarray(vertices, np.float64)
    return np.concatenate([[len(v), len(faces)], v.sum(axis=0), (v ** 2).sum(axis=0)])


def params_json(params: dict, face_budget: int) -> str:
    """The decomposition settings an entry was made with, as stored in the archive."""
    return json.dumps({"vhacd": params, "face_budget": face_budget}, sort_keys=True)


@functools.lru_cache(maxsize=4)
def _archive(path: Path) -> dict[str, np.ndarray] | None:
    if not path.exists():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def shipped_names(path: Path = SHIPPED_HULLS) -> set[str]:
    """Names of the instances with a shipped entry (whether it matches is `shipped_obj`'s test)."""
    archive = _archive(path)
    return set() if archive is None else {k[:-len("/obj")] for k in archive if k.endswith("/obj")}


def shipped_obj(name: str, vertices: np.ndarray, faces: np.ndarray, params: dict, face_budget: int,
                path: Path = SHIPPED_HULLS) -> str | None:
    """The shipped OBJ text of instance `name` if it was made with these settings from this
    geometry (see the module docstring), else None."""
    archive = _archive(path)
    if archive is None or f"{name}/obj" not in archive:
        return None
    if str(archive["params"]) != params_json(params, face_budget):
        return None
    stored, current = archive[f"{name}/fingerprint"], fingerprint(vertices, faces)
    if not (np.array_equal(stored[:2], current[:2]) and np.allclose(stored[2:], current[2:], rtol=1e-9, atol=1e-9)):
        return None
    return archive[f"{name}/obj"].tobytes().decode()


def write_archive(entries: dict[str, tuple[str, np.ndarray]], params: dict, face_budget: int,
                  path: Path = SHIPPED_HULLS) -> Path:
    """Write {name: (OBJ text, fingerprint)} with the settings to `path` (compressed npz)."""
    arrays = {"params": np.array(params_json(params, face_budget))}
    for name, (text, print_) in sorted(entries.items()):
        arrays[f"{name}/obj"] = np.frombuffer(text.encode(), np.uint8)
        arrays[f"{name}/fingerprint"] = np.asarray(print_, np.float64)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)
    _archive.cache_clear()
    return path
