"""Collision filters for posed grasp candidates (pure functions of boxes and poses).

A candidate is tested with the gripper open to its width and swept along its whole approach
(`pregrasp_distance` back along -z), against the table plane, the other objects' estimated shapes
(`grasping.shapes`: boxes, or prisms for symmetric objects) and the target's own estimated shape
(for the palm only: the fingers are meant to enter it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasping.config import GripperConfig, Workspace
from grasping.geometry import gripper_boxes_many
from grasping.shapes import Polytope, separation


@dataclass(frozen=True)
class FilterConfig:
    """Margins of the collision filters."""

    table_margin: float = 0.005
    """Palm and fingers must stay this far above the table plane z = 0 (m)."""
    max_upward: float = 0.1
    """Largest upward component of the approach direction (0 = horizontal; "not from below")."""
    other_margin: float = 0.005
    """Other objects' estimated shapes are grown by this much (m)."""
    palm_margin: float = 0.002
    """The target's estimated shape is grown by this much for the palm test (m)."""
    pregrasp_distance: float = 0.10
    """Length of the approach to sweep (m); must match `ExecutionConfig.pregrasp_distance`."""


def _gap(centres: np.ndarray, Rs: np.ndarray, halves: np.ndarray, shapes: list[Polytope]) -> np.ndarray:
    """(N,) smallest separation gap (m) between any part of each of N gripper poses and `shapes`."""
    n, parts = centres.shape[:2]
    flat_c = centres.reshape(n * parts, 3)
    flat_R = np.repeat(Rs, parts, axis=0)
    flat_h = halves.reshape(n * parts, 3)
    gap = np.full(n * parts, np.inf)
    for shape in shapes:
        gap = np.minimum(gap, separation(flat_c, flat_R, flat_h, shape))
    return gap.reshape(n, parts).min(axis=1)


def rejections(T_world_tcp: np.ndarray, widths: np.ndarray, target: Polytope, others: list[Polytope],
               config: FilterConfig = FilterConfig(), gripper: GripperConfig = GripperConfig(),
               workspace: Workspace = Workspace()) -> list[str | None]:
    """Why each of N posed candidates (N, 4, 4) is rejected, in test order "from_below" (approach
    points up), "workspace" (TCP or pre-grasp outside), "table" (a part dips below `table_margin`),
    "self" (the palm enters the target's shape), "others" (a part enters another object's shape); None
    for a candidate that passes."""
    T = np.asarray(T_world_tcp, float)
    widths = np.asarray(widths, float)
    reasons: list[str | None] = [None] * len(T)
    pre = T[:, :3, 3] - config.pregrasp_distance * T[:, :3, 2]
    low, high = np.asarray(workspace.low) - 1e-6, np.asarray(workspace.high) + 1e-6
    inside = np.all((T[:, :3, 3] >= low) & (T[:, :3, 3] <= high) & (pre >= low) & (pre <= high), axis=1)
    centres, Rs, halves = gripper_boxes_many(T, widths, gripper, sweep=config.pregrasp_distance)
    lowest = centres[:, :, 2] - np.einsum("nk,npk->np", np.abs(Rs[:, 2, :]), halves)
    tests = [("from_below", lambda idx: T[idx, 2, 2] > config.max_upward),
             ("workspace", lambda idx: ~inside[idx]),
             ("table", lambda idx: lowest[idx].min(axis=1) < config.table_margin),
             ("self", lambda idx: _gap(centres[idx, :1], Rs[idx], halves[idx, :1], [target]) <= config.palm_margin),
             ("others", lambda idx: _gap(centres[idx], Rs[idx], halves[idx], others) <= config.other_margin)]
    alive = np.arange(len(T))
    for name, failed in tests:           # each test only sees the candidates the earlier ones passed
        if alive.size == 0:
            break
        bad = failed(alive)
        for i in alive[bad]:
            reasons[i] = name
        alive = alive[~bad]
    return reasons


def rejection(T_world_tcp: np.ndarray, width: float, target: Polytope, others: list[Polytope],
              config: FilterConfig = FilterConfig(), gripper: GripperConfig = GripperConfig(),
              workspace: Workspace = Workspace()) -> str | None:
    """`rejections` of a single candidate."""
    return rejections(np.asarray(T_world_tcp, float)[None], [width], target, others, config, gripper, workspace)[0]


def clearance_levels(T_world_tcp: np.ndarray, widths: np.ndarray, others: list[Polytope], margins: tuple[float, ...],
                     gripper: GripperConfig = GripperConfig(), sweep: float = 0.10) -> np.ndarray:
    """(N,) how many of the `margins` each swept gripper pose (N, 4, 4) keeps from every other box."""
    centres, Rs, halves = gripper_boxes_many(np.asarray(T_world_tcp, float), widths, gripper, sweep=sweep)
    gap = _gap(centres, Rs, halves, others)
    return np.sum(gap[:, None] > np.asarray(margins, float)[None, :], axis=1)
