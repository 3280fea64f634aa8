"""Settings of the gripper, the workspace and the grasp execution phases.

Gripper frame = TCP frame (docs/design.md §frames): z = approach direction, x = the line between the fingertips,
origin at the centre between the fingertip pads. The fingers reach `tip_beyond_tcp` past the TCP
along +z and `finger_length - tip_beyond_tcp` behind it, where the palm begins.
"""
from __future__ import annotations

from dataclasses import dataclass, field

MAX_OPENING = 0.08
"""Largest opening between the finger pads (m), like a Franka hand."""


@dataclass(frozen=True)
class GripperConfig:
    """Geometry, mass and drive of the floating Franka-hand-like parallel-jaw gripper."""

    max_opening: float = MAX_OPENING
    """Largest pad-to-pad opening (m)."""
    finger_length: float = 0.054
    """Finger length along the approach axis (m)."""
    tip_beyond_tcp: float = 0.009
    """How far the fingertips reach past the TCP along +z (m)."""
    finger_width: float = 0.02
    """Finger size along the TCP y axis (m)."""
    finger_thickness: float = 0.01
    """Finger size along the closing (x) axis (m)."""
    palm_size: tuple[float, float, float] = (0.15, 0.06, 0.05)
    """Palm box size along TCP x, y, z (m); its front face is where the fingers begin."""
    palm_mass: float = 0.6
    """kg."""
    finger_mass: float = 0.03
    """kg per finger."""
    pad_friction: float = 1.5
    """Lateral friction of the fingers (Bullet multiplies it with the glass's 0.8)."""
    pad_spinning_friction: float = 0.01
    """Torsional friction of the finger pads, resisting rotation of a held object about x."""
    grip_force: float = 40.0
    """Force limit of each finger's drive while closing and holding (N)."""
    close_speed: float = 0.1
    """Closing speed of each finger (m/s)."""
    pose_max_force: float = 300.0
    """Force limit of the fixed constraint that drives the gripper pose (N), as in VGN."""

    @property
    def finger_back(self) -> float:
        """Distance from the TCP back to the palm's front face (m)."""
        return self.finger_length - self.tip_beyond_tcp


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box (world, m) where an action's TCP must lie, and the pre-grasp too."""

    low: tuple[float, float, float] = (-0.4, -0.4, 0.0)
    """Lower corner; z = 0 is the table top, so no TCP below the table."""
    high: tuple[float, float, float] = (0.4, 0.4, 0.5)
    """Upper corner."""


@dataclass(frozen=True)
class ShakeConfig:
    """The shake after the lift: a horizontal sway and a twist about the closing axis."""

    amplitude: float = 0.02
    """Peak horizontal displacement (m)."""
    twist_deg: float = 10.0
    """Peak rotation about the TCP x axis (degrees)."""
    frequency: float = 2.0
    """Hz."""
    cycles: int = 2
    """Full oscillations."""


@dataclass(frozen=True)
class ExecutionConfig:
    """Motion and timing of one grasp attempt."""

    pregrasp_distance: float = 0.10
    """Start of the approach, this far back along -z from the grasp pose (m)."""
    approach_step: float = 0.002
    """Approach increment (m); contact is checked after each."""
    contact_distance: float = 0.0005
    """During the approach, anything closer than this to the gripper counts as contact (m)."""
    close_time: float = 0.5
    """Longest closing phase (s); it ends early once the fingers stop."""
    lift_height: float = 0.15
    """Vertical lift after closing (m)."""
    lift_time: float = 0.5
    """Duration of the lift (s)."""
    hold_time: float = 0.1
    """Pause after the lift and after the shake before each check (s)."""
    shake: ShakeConfig = field(default_factory=ShakeConfig)
    """Shake after the lift."""
    min_clearance: float = 0.02
    """Success needs the held object's lowest point at least this high above the table (m)."""
    empty_width: float = 0.002
    """Fingers closed tighter than this (m) hold nothing."""
    blowup_check_every: int = 24
    """Steps between blow-up checks during the dynamic phases."""
