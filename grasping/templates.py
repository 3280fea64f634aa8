"""Category grasp templates in the canonical object frame, scaled by the (estimated) box extents.

Canonical frame (docs/design.md §nocs): box centre at the origin, y up along the axis of revolution, a mug's
handle along +x. A template is a TCP pose in that frame (z = approach, x = closing line) plus the
opening to use. Families:

- bottle "side" (fully open, and open a little beyond the diameter): TCP on the axis at body heights below the shoulder, approaching horizontally
  from every azimuth (and tilted along the axis), the fingers closing across the diameter;
- cup "side" (same, over the cup's height) and "rim": top-down, one finger inside the wall;
- mug "side" (approach from the side opposite the handle), "rim" (away from the handle) and
  "handle" (closing across the handle's outer bar, approached from outside at three elevations).

Bottle and cup templates cover all azimuths, so they do not depend on the estimated rotation about
y being right. Only the extents are used, never the true shape.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from assets.categories import check_category
from grasping.config import MAX_OPENING


@dataclass(frozen=True)
class TemplateConfig:
    """Where the template families put their grasps (fractions of the box height from the bottom)."""

    bottle_heights: tuple[float, ...] = (0.12, 0.18, 0.24, 0.30, 0.36)
    """Side grasp heights of a bottle: below the shoulder (which starts at >= 45 % of the height)."""
    cup_heights: tuple[float, ...] = (0.35, 0.5, 0.65)
    """Side grasp heights of a cup."""
    mug_heights: tuple[float, ...] = (0.4, 0.55)
    """Side grasp heights of a mug's body."""
    side_tilts_deg: tuple[float, ...] = (0.0, 25.0, -25.0)
    """Side approaches tilted along the axis by these angles (positive: from the top end's side);
    the fingers still close across the diameter. For a lying bottle these are top-down grasps
    pitched along the bottle."""
    azimuths: int = 24
    """Azimuths sampled around symmetric objects (side and rim families)."""
    mug_side_azimuths_deg: tuple[float, ...] = (135.0, 157.5, 180.0, 202.5, 225.0)
    """Directions (from +x, about y) of the pre-grasp side of a mug side grasp: away from the handle."""
    mug_rim_azimuths: int = 9
    """Rim positions on a mug, spread over the azimuths at least `mug_rim_handle_gap_deg` from the handle."""
    mug_rim_handle_gap_deg: float = 60.0
    """Rim grasps keep this far (degrees about y) from the handle direction +x."""
    handle_elevations_deg: tuple[float, ...] = (0.0, 30.0, 60.0)
    """Handle grasps: approach tilted downward by these angles from the horizontal."""
    side_clearance: float = 0.008
    """Side grasps come fully open and, as a narrower variant for clutter, open by this much beyond
    the body diameter on each side (m)."""
    rim_depth: float = 0.018
    """TCP depth below the rim for rim grasps (m)."""
    rim_wall: float = 0.0025
    """Assumed wall thickness at the rim (m): the TCP sits on the wall's mid-line."""
    rim_openings: tuple[float, ...] = (0.06, 0.04)
    """Openings for rim grasps (m): wide tolerates radial pose errors, narrow fits clutter."""
    handle_inset: float = 0.005
    """Handle bar centre, this far inside the box's +x face (m)."""
    handle_opening: float = 0.035
    """Opening for handle grasps (m)."""


@dataclass(frozen=True)
class GraspTemplate:
    """One grasp in the canonical frame."""

    kind: str
    """"side", "rim" or "handle"."""
    T_object_tcp: np.ndarray
    """(4, 4) TCP pose in the canonical frame."""
    width: float
    """Opening to approach with (m)."""
    object_width: float
    """Expected size of what ends up between the fingers (m)."""
    height: float
    """TCP height above the object's bottom face as a fraction of the box height."""


def tcp_poses(positions, approaches, closings) -> np.ndarray:
    """(N, 4, 4) TCP poses with z = approach and x = closing (made orthogonal to z), y = z x x,
    from (N, 3) arrays (or (3,) vectors, broadcast)."""
    positions, approaches, closings = np.broadcast_arrays(*(np.atleast_2d(np.asarray(a, float))
                                                            for a in (positions, approaches, closings)))
    z = approaches / np.linalg.norm(approaches, axis=1, keepdims=True)
    x = closings - np.sum(closings * z, axis=1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    T = np.zeros((len(z), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3], T[:, 3, 3] = x, np.cross(z, x), z, positions, 1.0
    return T


def tcp_pose(position, approach, closing) -> np.ndarray:
    """(4, 4) TCP pose with z = approach and x = closing (made orthogonal to z), y = z x x."""
    return tcp_poses(position, approach, closing)[0]


def _radial(angle: float) -> np.ndarray:
    """Unit vector in the canonical x-z plane at `angle` from +x about +y (x toward -z)."""
    return np.array([np.cos(angle), 0.0, -np.sin(angle)])


def _side(extents, heights, angles, axis_x, diameter, config) -> list[GraspTemplate]:
    widths = sorted({MAX_OPENING, min(MAX_OPENING, diameter + 2 * config.side_clearance)}, reverse=True)
    h, a, tilt, width = (g.ravel() for g in np.meshgrid(np.asarray(heights, float), np.asarray(angles, float),
                                                          np.deg2rad(config.side_tilts_deg), widths, indexing="ij"))
    outward = np.stack([np.cos(a), np.zeros_like(a), -np.sin(a)], 1)          # pre-grasp side
    up = np.array([0.0, 1.0, 0.0])
    centres = np.stack([np.full_like(h, axis_x), (h - 0.5) * extents[1], np.zeros_like(h)], 1)
    approaches = -np.cos(tilt)[:, None] * outward - np.sin(tilt)[:, None] * up
    poses = tcp_poses(centres, approaches, np.cross(up, outward))
    return [GraspTemplate("side", T, float(w), diameter, float(f)) for T, w, f in zip(poses, width, h)]


def _rim(extents, angles, axis_x, radius, config) -> list[GraspTemplate]:
    out = []
    r = radius - 0.5 * config.rim_wall
    y = 0.5 * extents[1] - config.rim_depth
    h = (y + 0.5 * extents[1]) / extents[1]
    for a in angles:
        position = np.array([axis_x, y, 0.0]) + r * _radial(a)
        T = tcp_pose(position, [0.0, -1.0, 0.0], _radial(a))
        for width in config.rim_openings:
            out.append(GraspTemplate("rim", T, width, config.rim_wall, h))
    return out


def _handle(extents, config) -> list[GraspTemplate]:
    out = []
    position = np.array([0.5 * extents[0] - config.handle_inset, 0.0, 0.0])
    for e in np.deg2rad(config.handle_elevations_deg):
        approach = [-np.cos(e), -np.sin(e), 0.0]
        out.append(GraspTemplate("handle", tcp_pose(position, approach, [0.0, 0.0, 1.0]),
                                 config.handle_opening, 2 * config.handle_inset, 0.5))
    return out


def category_templates(category: str, extents, config: TemplateConfig = TemplateConfig()) -> list[GraspTemplate]:
    """All templates of `category` for an object whose tight box has `extents` (3,) (m)."""
    check_category(category)
    extents = np.asarray(extents, float)
    if extents.shape != (3,) or not np.all(np.isfinite(extents)) or np.any(extents <= 0):
        raise ValueError(f"extents must be 3 positive finite sizes, got {extents}")
    around = 2 * np.pi * np.arange(config.azimuths) / config.azimuths
    if category == "bottle":
        return _side(extents, config.bottle_heights, around, 0.0, max(extents[0], extents[2]), config)
    if category == "cup":
        diameter = max(extents[0], extents[2])
        return (_side(extents, config.cup_heights, around, 0.0, diameter, config)
                + _rim(extents, around, 0.0, 0.5 * diameter, config))
    diameter = extents[2]                      # a mug's body: z extent; x adds the handle
    axis_x = -0.5 * extents[0] + 0.5 * diameter
    side = np.deg2rad(config.mug_side_azimuths_deg)
    gap = np.deg2rad(config.mug_rim_handle_gap_deg)
    rim = np.linspace(gap, 2 * np.pi - gap, config.mug_rim_azimuths)
    return (_side(extents, config.mug_heights, side, axis_x, diameter, config)
            + _rim(extents, rim, axis_x, 0.5 * diameter, config) + _handle(extents, config))
