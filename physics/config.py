"""Settings of the PyBullet world: integration, table, glass contact properties, settling, drops.

Friction in Bullet combines by multiplication (pair friction = f_a * f_b), so the per-body values
below are chosen for their products: glass on table 0.8 * 0.6 = 0.48, glass on a finger pad
0.8 * 1.5 = 1.2 (see `grasping.config.GripperConfig.pad_friction`).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PhysicsConfig:
    """Integration, table and contact settings of a `PhysicsWorld`."""

    time_step: float = 1.0 / 240.0
    """Simulation step (s)."""
    solver_iterations: int = 150
    """Constraint solver iterations per step (VGN uses 150)."""
    gravity: float = 9.81
    """Gravitational acceleration along world -z (m/s^2)."""
    table_half_size: tuple[float, float] = (0.5, 0.5)
    """Half side lengths (x, y) of the table top, centred at the world origin (m)."""
    table_thickness: float = 0.05
    """Thickness of the table box; its top face is the plane z = 0 (m)."""
    table_friction: float = 0.6
    """Lateral friction coefficient of the table (multiplied with the object's)."""
    glass_friction: float = 0.8
    """Lateral friction coefficient of the glass objects."""
    glass_restitution: float = 0.05
    """Restitution of the glass objects (the table's is the same)."""
    glass_rolling_friction: float = 2e-4
    """Rolling friction of the glass objects, so a lying bottle stops rolling."""
    glass_spinning_friction: float = 1e-3
    """Spinning (torsional) friction of the glass objects."""
    max_linear_speed: float = 5.0
    """An object moving faster than this (m/s) counts as a physics blow-up."""
    max_angular_speed: float = 150.0
    """An object spinning faster than this (rad/s) counts as a physics blow-up."""
    min_height: float = -0.05
    """An object whose canonical origin drops below this z (m) has fallen through or off the table."""


@dataclass(frozen=True)
class SettleConfig:
    """When a scene counts as static after a drop."""

    linear_speed: float = 0.005
    """Every object's speed must stay below this (m/s) ..."""
    angular_speed: float = 0.05
    """... and its angular speed below this (rad/s) ..."""
    check_every: int = 8
    """... checked every this many steps ..."""
    quiet_checks: int = 3
    """... for this many consecutive checks."""
    max_steps: int = 720
    """Give up after this many steps (3 s at 240 Hz) and report the scene as not settled."""


@dataclass(frozen=True)
class DropConfig:
    """How objects are placed above the table before they are dropped."""

    region_half_size: tuple[float, float] = (0.2, 0.2)
    """Half side lengths (x, y) of the square around the origin where object footprints must lie (m)."""
    min_gap: float = 0.012
    """Smallest horizontal gap between two objects' footprints at the drop (m)."""
    drop_height: tuple[float, float] = (0.002, 0.012)
    """Range of the lowest point's height above the table at release (m)."""
    max_tilt_deg: float = 8.0
    """Standing objects are tilted about a random horizontal axis by up to this angle."""
    bottle_lying_probability: float = 0.4
    """Chance that a bottle is dropped lying on its side (cups and mugs are dropped upright)."""
    placement_tries: int = 100
    """Rejection-sampling draws per object before a placement pass starts over."""
    placement_passes: int = 20
    """Placement passes before `reset` gives up with a ValueError."""
    max_attempts: int = 5
    """Whole-scene re-drops when the settled scene has a problem (object off the table, stacked,
    not at rest); after the last one the problems are reported, not hidden."""
    stacked_height: float = 0.006
    """A settled object whose lowest point is higher than this above the table rests on another (m)."""
