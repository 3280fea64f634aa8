"""Test fixture: synthesise valid `stereopose-shards-v1` directories from ray-cast boxes.

Each sample is a box of random extents in a random pose in front of a rectified rig (right camera =
left + baseline along x). Both crops are cast exactly: a ray per crop pixel centre, slab
intersection with the box; front/back NOCS = nearest/farthest hit. So the maps are geometrically
consistent (a true stereo pair) and the epipolar residual of the ground truth is ~0.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

IMAGE_W, IMAGE_H = 320, 240
FOCAL = 280.0


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def cast_box(origin: np.ndarray, dirs: np.ndarray, R: np.ndarray, t: np.ndarray, extents: np.ndarray):
    """Rays (camera frame) vs. the box -> (hit (P,), near (P, 3), far (P, 3)) object-frame points."""
    o = R.T @ (origin - t)
    d = dirs @ R                       # rows: R^T d
    half = extents / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-half - o) / d, (half - o) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (t_near < t_far) & (t_near > 0)
    return hit, o + t_near[:, None] * d, o + t_far[:, None] * d


def project(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    uvw = points @ K.T
    return uvw[:, :2] / uvw[:, 2:]


def synthetic_sample(rng: np.random.Generator, crop_size: int, baseline: float = 0.12) -> dict:
    """One sample's arrays (without the leading n axis), in the shard dtypes."""
    K = np.array([[FOCAL, 0, IMAGE_W / 2], [0, FOCAL, IMAGE_H / 2], [0, 0, 1]])
    category = int(rng.integers(0, 3))
    extents = rng.uniform(0.05, 0.12, 3)
    R = random_rotation(rng)
    t = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.5, 0.7)])
    scale = float(np.linalg.norm(extents))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * extents / 2
    cam = corners @ R.T + t
    left_uv, right_uv = project(cam, K), project(cam - [baseline, 0, 0], K)
    v_lo, v_hi = left_uv[:, 1].min(), left_uv[:, 1].max()
    width = max(np.ptp(left_uv[:, 0]), np.ptp(right_uv[:, 0]), v_hi - v_lo)
    size = 1.25 * width
    v0 = (v_lo + v_hi) / 2 - size / 2
    sample = {"category": category, "instance": int(rng.integers(0, 30)), "scene": 0, "slot": 1,
              "R": R, "t": t, "extents": extents, "nocs_scale": scale, "handle_visible": False,
              "K": K, "baseline": baseline}
    for view, uv, origin in (("left", left_uv, np.zeros(3)), ("right", right_uv, np.array([baseline, 0, 0]))):
        u0 = (uv[:, 0].min() + uv[:, 0].max()) / 2 - size / 2
        jj, ii = np.meshgrid(np.arange(crop_size), np.arange(crop_size))
        u = u0 + (jj.ravel() + 0.5) * size / crop_size
        v = v0 + (ii.ravel() + 0.5) * size / crop_size
        dirs = np.stack([(u - K[0, 2]) / FOCAL, (v - K[1, 2]) / FOCAL, np.ones_like(u)], axis=1)
        hit, near, far = cast_box(origin, dirs, R, t, extents)
        front = np.where(hit[:, None], near / scale + 0.5, 0.0)
        back = np.where(hit[:, None], far / scale + 0.5, 0.0)
        shade = np.where(hit[:, None], 0.3 + 0.6 * front, rng.uniform(0.0, 1.0, (len(u), 3)))
        sample[f"{view}_rgb"] = (shade.reshape(crop_size, crop_size, 3) * 255).astype(np.uint8)
        sample[f"{view}_mask"] = hit.reshape(crop_size, crop_size)
        sample[f"{view}_front"] = np.round(front * 65535).astype(np.uint16).reshape(crop_size, crop_size, 3)
        sample[f"{view}_back"] = np.round(back * 65535).astype(np.uint16).reshape(crop_size, crop_size, 3)
        sample[f"crop_{view}"] = np.array([u0, v0, size])
    faces = rng.integers(0, 3, 1024)
    pts = rng.uniform(-0.5, 0.5, (1024, 3))
    pts[np.arange(1024), faces] = rng.choice([-0.5, 0.5], 1024)
    sample["model_points"] = (pts * extents / scale + 0.5).astype(np.float16)
    return sample


DTYPES = {"category": np.int64, "instance": np.int64, "scene": np.int64, "slot": np.int64,
          "R": np.float32, "t": np.float32, "extents": np.float32, "nocs_scale": np.float32,
          "handle_visible": bool, "K": np.float32, "baseline": np.float32, "crop_left": np.float32,
          "crop_right": np.float32, "model_points": np.float16}


def write_shard_dir(root: str | Path, n_samples: int = 12, per_shard: int = 4, crop_size: int = 32,
                    seed: int = 0, split: str = "train") -> Path:
    """Write `n_samples` synthetic samples as shards of `per_shard` plus manifest.json; return root."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    entries = []
    for shard, start in enumerate(range(0, n_samples, per_shard)):
        samples = [synthetic_sample(rng, crop_size) for _ in range(min(per_shard, n_samples - start))]
        for k, s in enumerate(samples):
            s["scene"] = start + k
        arrays = {key: np.stack([np.asarray(s[key]) for s in samples]) for key in samples[0]}
        arrays = {key: a.astype(DTYPES.get(key, a.dtype)) for key, a in arrays.items()}
        name = f"shard-{shard:05d}.npz"
        np.savez_compressed(root / name, **arrays)
        entries.append({"file": name, "samples": len(samples), "scenes": [start, start + len(samples)]})
    manifest = {"format": "stereopose-shards-v1", "crop_size": crop_size, "split": split,
                "categories": ["bottle", "cup", "mug"], "seed": seed, "scenes": n_samples, "shards": entries}
    (root / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return root
