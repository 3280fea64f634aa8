"""The env action (docs/design.md §action): TCP position (3, world), quaternion (4, x y z w), opening width (m).

`parse_action` checks an action and turns it into a TCP pose and a width; every problem raises a
ValueError that names it. `make_action` is the inverse.
"""
from __future__ import annotations

import numpy as np

from physics.transforms import pose_from_pos_quat, pos_quat_from_pose
from grasping.config import MAX_OPENING, Workspace

ACTION_SIZE = 8
TOLERANCE = 1e-6
"""Slack on the width and workspace bounds (m), so float32 round-off of a bound is accepted."""
QUATERNION_MIN_NORM = 1e-6
"""Quaternions shorter than this count as zero."""


def parse_action(action, workspace: Workspace = Workspace(),
                 max_opening: float = MAX_OPENING) -> tuple[np.ndarray, float]:
    """(T_world_tcp (4, 4), width) of a valid action; the quaternion is normalised.

    Raises ValueError for: a non-numeric value or a shape other than (8,); NaN or infinite
    entries; a zero quaternion; a width outside [0, max_opening]; a TCP outside `workspace`.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"action must be numeric, got {action!r}") from err
    if a.shape != (ACTION_SIZE,):
        raise ValueError(f"action must have shape ({ACTION_SIZE},) = position 3, quaternion xyzw 4, width 1; "
                         f"got shape {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        names = ["x", "y", "z", "qx", "qy", "qz", "qw", "width"]
        raise ValueError(f"action has NaN or infinite entries: {', '.join(names[i] for i in bad)}")
    quat = a[3:7]
    norm = float(np.linalg.norm(quat))
    if norm < QUATERNION_MIN_NORM:
        raise ValueError(f"action quaternion is zero (norm {norm:.3g}); give a rotation as x y z w")
    width = float(a[7])
    if not -TOLERANCE <= width <= max_opening + TOLERANCE:
        raise ValueError(f"action width {width:.4g} m is outside [0, {max_opening:g}] m")
    low, high = np.asarray(workspace.low), np.asarray(workspace.high)
    pos = a[:3]
    if np.any(pos < low - TOLERANCE) or np.any(pos > high + TOLERANCE):
        raise ValueError(f"action TCP position {np.round(pos, 4).tolist()} is outside the workspace box "
                         f"{list(workspace.low)} .. {list(workspace.high)}")
    return pose_from_pos_quat(pos, quat / norm), float(np.clip(width, 0.0, max_opening))


def make_action(T_world_tcp: np.ndarray, width: float, dtype=np.float32) -> np.ndarray:
    """(8,) action of a TCP pose (4, 4) and an opening width (m); float32 like a default gym Box."""
    pos, quat = pos_quat_from_pose(T_world_tcp)
    return np.concatenate([pos, quat, [width]]).astype(dtype)


def in_workspace(position: np.ndarray, workspace: Workspace = Workspace()) -> bool:
    """Whether a world position (3,) lies inside the workspace box."""
    position = np.asarray(position, float)
    return bool(np.all(position >= np.asarray(workspace.low) - TOLERANCE)
                and np.all(position <= np.asarray(workspace.high) + TOLERANCE))
