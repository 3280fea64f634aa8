"""The stereo rig: OpenCV pinhole intrinsics, camera poses, and sampling views of the table.

Pixel convention: OpenCV, pixel (row i, column j) has its centre at (u, v) = (j, i); an ideal
principal point at the image centre is therefore cx = W/2 − 0.5, cy = H/2 − 0.5.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

CV_TO_MITSUBA = np.diag([-1.0, -1.0, 1.0, 1.0])
"""Right-multiply an OpenCV camera pose by this to get Mitsuba's camera to_world (x left, y up)."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics with square pixels and a centred principal point."""

    width: int
    height: int
    fx: float
    """Focal length in pixels (= fy)."""

    @property
    def K(self) -> np.ndarray:
        """(3, 3) OpenCV camera matrix."""
        return np.array([[self.fx, 0.0, self.width / 2 - 0.5], [0.0, self.fx, self.height / 2 - 0.5], [0, 0, 1.0]])

    @property
    def fov_x_deg(self) -> float:
        """Horizontal field of view (degrees), Mitsuba's `fov` with fov_axis='x'."""
        return float(np.degrees(2 * np.arctan(self.width / (2 * self.fx))))

    @classmethod
    def from_fov(cls, width: int, height: int, fov_x_deg: float) -> "Intrinsics":
        """Intrinsics with the given horizontal field of view."""
        return cls(width, height, width / (2 * np.tan(np.radians(fov_x_deg) / 2)))


def translation(x: float, y: float, z: float) -> np.ndarray:
    """(4, 4) pure translation."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


@dataclass(frozen=True)
class StereoRig:
    """A rectified stereo pair plus the active-stereo IR pair (docs/design.md §frames)."""

    intrinsics: Intrinsics
    T_world_left: np.ndarray
    """(4, 4) pose of the left (reference) camera, OpenCV axes."""
    baseline: float = 0.12
    """RGB stereo baseline (m): right = left shifted by +baseline along the left x axis."""
    ir_baseline: float = 0.055
    """IR pair baseline (m); the left IR camera coincides with the left RGB camera."""

    @property
    def T_world_right(self) -> np.ndarray:
        return self.T_world_left @ translation(self.baseline, 0, 0)

    @property
    def T_world_ir_right(self) -> np.ndarray:
        return self.T_world_left @ translation(self.ir_baseline, 0, 0)

    @property
    def T_world_projector(self) -> np.ndarray:
        """The dot projector sits between the IR cameras, looking along the camera axis."""
        return self.T_world_left @ translation(0.5 * self.ir_baseline, 0, 0)

    def pose(self, view: str) -> np.ndarray:
        """(4, 4) OpenCV pose of `view` in ("left", "right", "ir_left", "ir_right")."""
        poses = {"left": self.T_world_left, "right": self.T_world_right, "ir_left": self.T_world_left,
                 "ir_right": self.T_world_ir_right}
        if view not in poses:
            raise ValueError(f"unknown view {view!r}; expected one of {list(poses)}")
        return poses[view]


def look_at(eye: np.ndarray, target: np.ndarray, roll: float = 0.0) -> np.ndarray:
    """(4, 4) OpenCV camera pose at `eye` looking at `target`, image "down" toward world −z.

    `roll` (rad) rotates the camera about its optical axis.
    """
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(np.array([0.0, 0.0, -1.0]), z)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera looks straight along the vertical; choose another eye or target")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


@dataclass(frozen=True)
class CameraSampling:
    """Where the rig is placed around the table (world frame, table top z = 0)."""

    distance: tuple[float, float] = (0.45, 0.75)
    """Range of distances from the eye to the look-at target (m)."""
    elevation_deg: tuple[float, float] = (30.0, 65.0)
    """Range of angles above the table plane."""
    target_jitter: float = 0.05
    """Half-size of the square around the table centre the camera looks at (m)."""
    roll_deg: float = 3.0
    """Maximum absolute roll about the optical axis."""


def sample_camera_pose(rng: np.random.Generator, centre: np.ndarray = np.zeros(3),
                       sampling: CameraSampling = CameraSampling()) -> np.ndarray:
    """A random left-camera pose looking at the objects around `centre` (world)."""
    target = np.asarray(centre, float) + np.array([*rng.uniform(-1, 1, 2) * sampling.target_jitter,
                                                   rng.uniform(0.0, 0.04)])
    distance = rng.uniform(*sampling.distance)
    elevation = np.radians(rng.uniform(*sampling.elevation_deg))
    azimuth = rng.uniform(0, 2 * np.pi)
    eye = target + distance * np.array([np.cos(elevation) * np.cos(azimuth),
                                        np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    return look_at(eye, target, np.radians(rng.uniform(-sampling.roll_deg, sampling.roll_deg)))


def camera_rays_at(K: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (N, 3) in the camera frame through pixel positions uv (N, 2), and
    z_per_t (N,): the camera-z depth reached per unit of ray length."""
    uv = np.asarray(uv, np.float64)
    d = np.stack([(uv[:, 0] - K[0, 2]) / K[0, 0], (uv[:, 1] - K[1, 2]) / K[1, 1], np.ones(len(uv))], -1)
    norm = np.linalg.norm(d, axis=1)
    d /= norm[:, None]
    return d, 1.0 / norm


def pixel_rays_at(K: np.ndarray, T_world_camera: np.ndarray, uv: np.ndarray):
    """Rays through pixel positions uv (N, 2) (OpenCV: pixel centres at integers).

    Returns origin (3,), unit world directions (N, 3), and z_per_t (N,): the camera-z depth
    reached per unit of ray length (so z = t * z_per_t).
    """
    d, z_per_t = camera_rays_at(K, uv)
    return T_world_camera[:3, 3].copy(), d @ T_world_camera[:3, :3].T, z_per_t


def pixel_grid(width: int, height: int) -> np.ndarray:
    """(H*W, 2) pixel-centre coordinates (u, v), row-major."""
    v, u = np.mgrid[0:height, 0:width]
    return np.stack([u.ravel(), v.ravel()], 1).astype(np.float64)


@lru_cache(maxsize=4)
def _camera_grid_rays(intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """`camera_rays_at` through every pixel centre (read-only arrays, shared between calls)."""
    d, z_per_t = camera_rays_at(intrinsics.K, pixel_grid(intrinsics.width, intrinsics.height))
    d.flags.writeable = z_per_t.flags.writeable = False
    return d, z_per_t


def pixel_rays(intrinsics: Intrinsics, T_world_camera: np.ndarray):
    """`pixel_rays_at` through every pixel centre, row-major (the same values, the camera-frame
    grid computed once per intrinsics). z_per_t is read-only."""
    d, z_per_t = _camera_grid_rays(intrinsics)
    return T_world_camera[:3, 3].copy(), d @ T_world_camera[:3, :3].T, z_per_t


def project(K: np.ndarray, T_camera_world: np.ndarray, points_world: np.ndarray) -> np.ndarray:
    """(N, 2) pixel coordinates of world points (N, 3)."""
    p = points_world @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    uv = p @ K.T
    return uv[:, :2] / uv[:, 2:3]
