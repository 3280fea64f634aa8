"""Category keypoints in the canonical object frame (metres, box centre origin, y up, handle +x).

- bottle: `bottom`, `top` — the ends of the axis, as TOD's bottles (2 keypoints, so the fitted
  rotation about the axis is arbitrary: the category is symmetric about it anyway);
- cup: `bottom`, `top` on the axis and four `rim` points 90° apart on the rim circle; the rim
  points form a cyclic group (any rotation about y maps the set onto itself), so losses take the
  minimum over its 4 cyclic orderings;
- mug: `bottom`, `top` on the body axis and `handle_top`, `handle_outer`, `handle_bottom` (the
  handle's highest, outermost and lowest surface points, projected onto its plane z = 0).

Instance keypoints come from the instance's geometry; the estimator fits the category's mean
keypoints (over the train instances) with a free scale and takes extents = mean extents × scale.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from assets import CATEGORIES, DEFAULT_COUNTS, GlassAsset, make_asset

KEYPOINT_NAMES: dict[str, tuple[str, ...]] = {
    "bottle": ("bottom", "top"),
    "cup": ("bottom", "top", "rim_0", "rim_1", "rim_2", "rim_3"),
    "mug": ("bottom", "top", "handle_top", "handle_outer", "handle_bottom"),
}
CYCLIC_GROUPS: dict[str, tuple[tuple[int, ...], ...]] = {"bottle": (), "cup": ((2, 3, 4, 5),), "mug": ()}
"""Index groups whose cyclic shifts are equivalent labelings."""
MAX_KEYPOINTS = max(len(v) for v in KEYPOINT_NAMES.values())
RIM_BAND = 0.003
"""Vertices this close (m) below a cup's top form its rim."""


def instance_keypoints(asset: GlassAsset) -> np.ndarray:
    """(K_c, 3) keypoints of one instance in its canonical frame (metres)."""
    v = np.asarray(asset.vertices, np.float64)
    y_min, y_max = v[:, 1].min(), v[:, 1].max()
    if asset.category == "bottle":
        return np.array([[0.0, y_min, 0.0], [0.0, y_max, 0.0]])
    if asset.category == "cup":
        rim = v[v[:, 1] > y_max - RIM_BAND]
        r = np.hypot(rim[:, 0], rim[:, 2]).max()
        angles = np.arange(4) * (np.pi / 2)
        ring = np.stack([r * np.cos(angles), np.full(4, y_max), r * np.sin(angles)], 1)
        return np.concatenate([[[0.0, y_min, 0.0], [0.0, y_max, 0.0]], ring])
    if asset.category == "mug":
        body = v[np.unique(asset.faces[asset.part_labels == 0])]
        handle = v[np.unique(asset.faces[asset.part_labels == 1])]
        if len(handle) == 0:
            raise ValueError(f"{asset.name}: no handle faces")
        axis_x = 0.5 * (body[:, 0].min() + body[:, 0].max())
        points = [[axis_x, body[:, 1].min(), 0.0], [axis_x, body[:, 1].max(), 0.0]]
        for k, pick in ((1, np.argmax), (0, np.argmax), (1, np.argmin)):   # top (max y), outer (max x), bottom
            p = handle[pick(handle[:, k])]
            points.append([p[0], p[1], 0.0])
        return np.array(points)
    raise ValueError(f"no keypoints defined for category {asset.category!r}")


@lru_cache(maxsize=512)
def keypoints_of(category: str, split: str, index: int) -> np.ndarray:
    """Cached `instance_keypoints` of a procedural instance (read-only)."""
    points = instance_keypoints(make_asset(category, split, index))
    points.setflags(write=False)
    return points


def category_keypoint_table(split: str = "train", instances: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(canonical (n_cat, MAX_KEYPOINTS, 3), mean extents (n_cat, 3)): per category the mean
    keypoints and extents over its first `instances` (default: all) instances of `split`;
    unused keypoint rows are 0."""
    count = instances or DEFAULT_COUNTS[split]
    canonical = np.zeros((len(CATEGORIES), MAX_KEYPOINTS, 3))
    extents = np.zeros((len(CATEGORIES), 3))
    for c, name in enumerate(CATEGORIES):
        points = np.mean([keypoints_of(name, split, i) for i in range(count)], axis=0)
        canonical[c, :len(points)] = points
        extents[c] = np.mean([make_asset(name, split, i).extents for i in range(count)], axis=0)
    return canonical.astype(np.float32), extents.astype(np.float32)


def keypoint_counts() -> np.ndarray:
    """(n_cat,) number of keypoints per category in CATEGORIES order."""
    return np.array([len(KEYPOINT_NAMES[c]) for c in CATEGORIES], np.int64)


def cyclic_orderings(category: str) -> np.ndarray:
    """(O, K_c) index permutations that relabel the keypoints equivalently (identity first):
    every combination of cyclic shifts of the category's groups."""
    base = np.arange(len(KEYPOINT_NAMES[category]))
    orders = [base]
    for group in CYCLIC_GROUPS[category]:
        grown = []
        for order in orders:
            for shift in range(len(group)):
                o = order.copy()
                o[list(group)] = np.roll(np.array(group), -shift)
                grown.append(o)
        orders = grown
    return np.stack(orders)


def padded_orderings() -> np.ndarray:
    """(n_cat, O_max, MAX_KEYPOINTS) orderings per category, padded by repeating the identity
    (repeats do not change a minimum) and with unused keypoints mapped to themselves."""
    per = [cyclic_orderings(c) for c in CATEGORIES]
    o_max = max(len(p) for p in per)
    out = np.tile(np.arange(MAX_KEYPOINTS), (len(CATEGORIES), o_max, 1))
    for c, orders in enumerate(per):
        full = np.tile(np.arange(MAX_KEYPOINTS), (len(orders), 1))
        full[:, :orders.shape[1]] = orders
        out[c, :len(orders)] = full
        out[c, len(orders):] = full[0]
    return out
