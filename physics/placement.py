"""Random drop poses above the table: upright-ish cups and mugs, upright or lying bottles, no overlaps.

Pure functions of the assets' hull vertices and a `np.random.Generator`. A pose is the (4, 4)
world pose of an object's canonical frame (y up = the axis of revolution).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from physics.config import DropConfig
from physics.transforms import make_pose, rotation_about

Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Rotation taking the canonical y axis to world +z (a standing object)."""
Y_ALONG_X = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""Rotation taking the canonical y axis to world +x (a lying object)."""


def sample_orientation(category: str, rng: np.random.Generator, config: DropConfig) -> np.ndarray:
    """(3, 3) object-to-world rotation: random yaw, a small random tilt; bottles may lie down."""
    yaw = rotation_about([0.0, 0.0, 1.0], rng.uniform(0.0, 2.0 * np.pi))
    tilt_axis = np.array([*rng.normal(size=2), 0.0])
    tilt = rotation_about(tilt_axis, np.deg2rad(config.max_tilt_deg) * rng.random())
    lying = category == "bottle" and rng.random() < config.bottle_lying_probability
    if lying:
        roll = rotation_about([0.0, 1.0, 0.0], rng.uniform(0.0, 2.0 * np.pi))  # about the bottle axis
        return tilt @ yaw @ Y_ALONG_X @ roll
    return tilt @ yaw @ Y_UP


def footprint(hull_vertices: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(k, 2) counter-clockwise convex polygon of the rotated hull projected on the table plane."""
    xy = (hull_vertices @ R.T)[:, :2]
    return xy[ConvexHull(xy).vertices]


def _edge_normals(polygon: np.ndarray) -> np.ndarray:
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], 1)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def polygons_overlap(a: np.ndarray, b: np.ndarray, gap: float = 0.0) -> bool:
    """Whether convex polygons a (n, 2) and b (m, 2) come closer than `gap` along every edge normal.

    Separating-axis test on the edge normals of both: False as soon as one axis separates the
    projections by more than `gap` (conservative for gap > 0 near corners).
    """
    for axis in np.concatenate([_edge_normals(a), _edge_normals(b)]):
        pa, pb = a @ axis, b @ axis
        if pa.min() > pb.max() + gap or pb.min() > pa.max() + gap:
            return False
    return True


def _place_all(categories: list[str], hulls: list[np.ndarray], rng: np.random.Generator,
               config: DropConfig) -> list[np.ndarray] | None:
    """One sequential placement pass; None when some object found no free spot."""
    hx, hy = config.region_half_size
    placed: list[np.ndarray] = []
    poses = []
    for category, hull in zip(categories, hulls):
        for _ in range(config.placement_tries):
            R = sample_orientation(category, rng, config)
            shape = footprint(hull, R)
            lo, hi = shape.min(0), shape.max(0)
            low_x, high_x, low_y, high_y = -hx - lo[0], hx - hi[0], -hy - lo[1], hy - hi[1]
            if low_x > high_x or low_y > high_y:
                continue
            centre = np.array([rng.uniform(low_x, high_x), rng.uniform(low_y, high_y)])
            moved = shape + centre
            if any(polygons_overlap(moved, other, config.min_gap) for other in placed):
                continue
            z = rng.uniform(*config.drop_height) - float((hull @ R[2]).min())
            placed.append(moved)
            poses.append(make_pose(R, [centre[0], centre[1], z]))
            break
        else:
            return None
    return poses


def sample_drop_poses(categories: list[str], hulls: list[np.ndarray], rng: np.random.Generator,
                      config: DropConfig) -> list[np.ndarray]:
    """(4, 4) drop poses, one per object, with footprints inside the region and apart by `min_gap`.

    Objects are placed one after another (rejection sampling, `placement_tries` draws each); a pass
    that gets stuck starts over, up to `placement_passes` times. Each object's lowest point is
    `drop_height` above z = 0. Raises ValueError when no pass succeeds (too many or too large
    objects for the region).
    """
    for _ in range(config.placement_passes):
        poses = _place_all(categories, hulls, rng, config)
        if poses is not None:
            return poses
    raise ValueError(f"could not place {len(categories)} objects ({', '.join(categories)}) without overlap in "
                     f"{config.placement_passes} passes; use fewer objects or a larger drop region")
