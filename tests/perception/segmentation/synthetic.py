"""Synthetic segmentation shards for the tests: random pixels, two boxes per view (a bottle and
a mug), the right view the left shifted 6 px (in the disparity range of fx 50 px)."""
import json

import numpy as np

from perception.segmentation.shards import FORMAT, write_segmentation_shard


def synthetic_scene(index: int, h: int = 48, w: int = 64) -> dict:
    rng = np.random.default_rng(index)
    mask = np.zeros((h, w), np.uint8)
    mask[10:30, 8:20] = 1
    mask[12:40, 30:44] = 2
    return {"left_rgb": rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
            "right_rgb": rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
            "left_mask": mask, "right_mask": np.roll(mask, -6, axis=1),
            "category": np.array([0, 2, -1, -1, -1, -1]), "K": np.diag([50.0, 50.0, 1.0]), "baseline": np.float32(0.12),
            "scene": np.int64(index)}


def write_synthetic_shards(root, scenes: int = 4, per: int = 2, h: int = 48, w: int = 64) -> None:
    """A shard directory of synthetic scenes (random pixels, two boxes per view)."""
    root.mkdir(parents=True, exist_ok=True)
    shards = []
    for k in range(0, scenes, per):
        name = f"shard-{k // per:05d}.npz"
        n = write_segmentation_shard(root / name, [synthetic_scene(i, h, w) for i in range(k, min(k + per, scenes))],
                                     h, w, 6)
        shards.append({"file": name, "samples": n, "scenes": [k, k + n]})
    manifest = {"format": FORMAT, "width": w, "height": h, "max_objects": 6, "split": "train", "seed": 0,
                "generator": {"width": w, "height": h, "spp": 4, "denoise": True}, "scenes": scenes, "shards": shards}
    (root / "manifest.json").write_text(json.dumps(manifest))
