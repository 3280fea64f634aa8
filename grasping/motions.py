"""Gripper target trajectories for the lift and the shake: lists of (4, 4) TCP poses, one per step."""
from __future__ import annotations

import numpy as np

from physics.transforms import rotations_about
from grasping.config import ShakeConfig

WORLD_UP = np.array([0.0, 0.0, 1.0])


def lift_targets(T_start: np.ndarray, height: float, duration: float, dt: float) -> list[np.ndarray]:
    """Straight up by `height` (m) over `duration` (s), smoothstep-timed, keeping the orientation."""
    n = max(1, int(round(duration / dt)))
    targets = []
    for k in range(1, n + 1):
        s = k / n
        T = np.array(T_start, float)
        T[:3, 3] += WORLD_UP * height * (3 * s**2 - 2 * s**3)
        targets.append(T)
    return targets


def sway_direction(T_tcp: np.ndarray) -> np.ndarray:
    """Horizontal unit vector across the closing line (shear on the pads); world x if x is vertical."""
    direction = np.cross(WORLD_UP, T_tcp[:3, 0])
    norm = np.linalg.norm(direction)
    return direction / norm if norm > 0.1 else np.array([1.0, 0.0, 0.0])


def shake_targets(T_start: np.ndarray, shake: ShakeConfig, dt: float) -> list[np.ndarray]:
    """Sway along `sway_direction` and twist about the TCP x axis, sinusoidally under a half-sine
    envelope (starts and ends at rest at `T_start`)."""
    duration = shake.cycles / shake.frequency
    n = max(1, int(round(duration / dt)))
    sway = sway_direction(T_start)
    waves = []
    for k in range(1, n + 1):
        t = k * dt
        waves.append(np.sin(2 * np.pi * shake.frequency * t) * np.sin(np.pi * t / duration))
    twists = rotations_about(T_start[:3, 0], np.deg2rad(shake.twist_deg) * np.array(waves))
    targets = []
    for wave, twist in zip(waves, twists):
        T = np.array(T_start, float)
        T[:3, :3] = twist @ T_start[:3, :3]
        T[:3, 3] += shake.amplitude * wave * sway
        targets.append(T)
    return targets
