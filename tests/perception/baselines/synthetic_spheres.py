"""Analytic sphere scenes for tests that must not render: crop shards in the
`stereopose-shards-v1` format (with `left_depth`) and an env-like observation.

A sphere of radius r at camera point c with R = I and extents (2r, 2r, 2r): depth by ray-sphere
intersection at the pixel centres, NOCS q = (p - c) / s + 0.5 with s = |extents| = 2 sqrt(3) r,
so the stored depth, NOCS and pose agree exactly (as the renderer's shards do).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from perception import Observation
from perception.stereopose.shards import FORMAT, NOCS_DIVISOR, SHARD_FIELDS
from perception.training.shard_format import concrete_shape

K = np.array([[150.0, 0.0, 80.0], [0.0, 150.0, 60.0], [0.0, 0.0, 1.0]])
"""Intrinsics of a 160 x 120 image."""


def sphere_depth(u: np.ndarray, v: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """z-depth of the near intersection of the rays through pixels (u, v) (any shape) with the
    sphere; 0 where a ray misses it."""
    d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    a, b = (d * d).sum(-1), -2.0 * (d @ centre)
    disc = b * b - 4.0 * a * (centre @ centre - radius ** 2)
    z = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a)
    return np.where(disc > 0, z, 0.0)


def _sample(rng: np.random.Generator, crop: int) -> dict[str, np.ndarray]:
    """One per-object sample of a sphere (arrays without the leading n axis)."""
    radius = rng.uniform(0.04, 0.06)
    centre = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.5, 0.7)])
    scale = 2.0 * np.sqrt(3.0) * radius
    u_c, v_c = K[0, 0] * centre[0] / centre[2] + K[0, 2], K[1, 1] * centre[1] / centre[2] + K[1, 2]
    size = 2.6 * K[0, 0] * radius / centre[2]
    box = np.array([u_c - size / 2, v_c - size / 2, size])
    grid = (np.arange(crop) + 0.5) * size / crop
    u, v = np.meshgrid(box[0] + grid, box[1] + grid)
    z = sphere_depth(u, v, centre, radius)
    mask = z > 0
    points = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=-1)
    nocs = np.where(mask[..., None], (points - centre) / scale + 0.5, 0.0)
    rgb = rng.integers(0, 256, (crop, crop, 3)).astype(np.uint8)
    unit = rng.normal(size=(1024, 3))
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    return {"left_rgb": rgb, "right_rgb": rgb, "left_mask": mask, "right_mask": mask,
            "left_front": np.round(nocs * NOCS_DIVISOR).astype(np.uint16), "left_depth": z.astype(np.float32),
            "R": np.eye(3), "t": centre, "extents": np.full(3, 2 * radius), "nocs_scale": scale,
            "crop_left": box, "crop_right": box, "K": K, "baseline": 0.12,
            "model_points": unit * radius / scale + 0.5}


def write_sphere_shards(root: Path, samples: int = 8, crop: int = 32, seed: int = 0) -> Path:
    """A one-shard crop-shard directory of `samples` spheres (categories cycling 0, 1, 2)."""
    rng = np.random.default_rng(seed)
    items = [_sample(rng, crop) for _ in range(samples)]
    arrays = {}
    for key, (shape, dtype) in SHARD_FIELDS.items():
        if key in items[0]:
            arrays[key] = np.stack([item[key] for item in items]).astype(dtype)
        else:
            arrays[key] = np.zeros(concrete_shape(shape, {"n": samples, "S": crop}), dtype)
    arrays["category"] = (np.arange(samples) % 3).astype(np.int64)
    arrays["left_depth"] = np.stack([item["left_depth"] for item in items])
    root.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(root / "shard-00000.npz", **arrays)
    manifest = {"format": FORMAT, "crop_size": crop, "split": "train", "categories": ["bottle", "cup", "mug"],
                "seed": seed, "shards": [{"file": "shard-00000.npz", "samples": samples, "scenes": [0, samples]}]}
    (root / "manifest.json").write_text(json.dumps(manifest))
    return root


def sphere_observation() -> tuple[Observation, np.ndarray]:
    """(160 x 120 observation of two spheres, slot 1 a bottle and slot 2 a mug, whose raw depth
    lacks a band of rows; the exact depth)."""
    u, v = np.meshgrid(np.arange(160) + 0.5, np.arange(120) + 0.5)
    depth = np.zeros((120, 160))
    mask = np.zeros((120, 160), np.uint8)
    for slot, (centre, radius) in enumerate(((np.array([-0.08, 0.0, 0.6]), 0.05),
                                             (np.array([0.08, 0.02, 0.65]), 0.05)), start=1):
        z = sphere_depth(u, v, centre, radius)
        hit = (z > 0) & (mask == 0)
        depth[hit], mask[hit] = z[hit], slot
    raw = depth.copy()
    raw[50:58] = 0.0
    rgb = np.random.default_rng(1).integers(0, 256, (120, 160, 3)).astype(np.uint8)
    obs = {"left_rgb": rgb, "right_rgb": rgb, "depth": raw.astype(np.float32), "instance_mask": mask,
           "instance_mask_right": mask, "category": np.array([0, 2, -1]), "K": K, "baseline": np.array([0.12]),
           "T_world_camera": np.eye(4)}
    return Observation.from_dict(obs), depth.astype(np.float32)
