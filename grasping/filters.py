"""Collision filters for posed grasp candidates (pure functions of boxes and poses).

A candidate is tested with the gripper open to its width and swept along its whole approach
(`pregrasp_distance` back along -z), against the table plane, the other objects' estimated boxes,
and the target's own estimated box (for the palm only: the fingers are meant to enter it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasping.action import in_workspace
from grasping.config import GripperConfig, Workspace
from grasping.geometry import Box, boxes_overlap, gripper_boxes


@dataclass(frozen=True)
class FilterConfig:
    """Margins of the collision filters."""

    table_margin: float = 0.005
    """Palm and fingers must stay this far above the table plane z = 0 (m)."""
    max_upward: float = 0.1
    """Largest upward component of the approach direction (0 = horizontal; "not from below")."""
    other_margin: float = 0.005
    """Other objects' estimated boxes are grown by this much (m)."""
    palm_margin: float = 0.002
    """The target's estimated box is grown by this much for the palm test (m)."""
    pregrasp_distance: float = 0.10
    """Length of the approach to sweep (m); must match `ExecutionConfig.pregrasp_distance`."""


def from_below(T_world_tcp: np.ndarray, config: FilterConfig) -> bool:
    """Whether the approach direction (TCP z) points upward by more than `max_upward`."""
    return bool(T_world_tcp[2, 2] > config.max_upward)


def hits_table(boxes: dict[str, Box], config: FilterConfig) -> bool:
    """Whether any gripper box dips below `table_margin`."""
    return any(box.lowest_z() < config.table_margin for box in boxes.values())


def hits_others(boxes: dict[str, Box], others: list[Box], margin: float) -> bool:
    """Whether any gripper box overlaps another object's box grown by `margin`."""
    return any(boxes_overlap(box, other.inflated(margin)) for box in boxes.values() for other in others)


def palm_hits_target(boxes: dict[str, Box], target: Box, config: FilterConfig) -> bool:
    """Whether the swept palm enters the target's own box."""
    return boxes_overlap(boxes["palm"], target.inflated(config.palm_margin))


def rejection(T_world_tcp: np.ndarray, width: float, target: Box, others: list[Box],
              config: FilterConfig = FilterConfig(), gripper: GripperConfig = GripperConfig(),
              workspace: Workspace = Workspace()) -> str | None:
    """Why a posed candidate is rejected ("from_below", "workspace", "table", "self", "others"), or None."""
    if from_below(T_world_tcp, config):
        return "from_below"
    pre = T_world_tcp[:3, 3] - config.pregrasp_distance * T_world_tcp[:3, 2]
    if not (in_workspace(T_world_tcp[:3, 3], workspace) and in_workspace(pre, workspace)):
        return "workspace"
    boxes = gripper_boxes(T_world_tcp, width, gripper, sweep=config.pregrasp_distance)
    if hits_table(boxes, config):
        return "table"
    if palm_hits_target(boxes, target, config):
        return "self"
    if hits_others(boxes, others, config.other_margin):
        return "others"
    return None


def clearance_levels(T_world_tcp: np.ndarray, width: float, others: list[Box], margins: tuple[float, ...],
                     gripper: GripperConfig = GripperConfig(), sweep: float = 0.10) -> int:
    """How many of the increasing `margins` the swept gripper keeps from every other box."""
    boxes = gripper_boxes(T_world_tcp, width, gripper, sweep=sweep)
    return sum(1 for m in margins if not hits_others(boxes, others, m))
