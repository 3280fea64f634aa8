"""Closed (r, y) cross-sections of thick-walled glass vessels, ready to revolve.

A vessel is described by its outer wall, a polyline (r, y) with y increasing from the floor
(y = 0) to the top of the wall. The cross-section adds a rounded outer foot, a rim rounded by a
half circle across the wall, an inner wall offset inward along the normals by the wall thickness,
a rounded inner floor at the base thickness and an optional punt (a raised bottom centre).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class VesselSection:
    """Wall and base dimensions of a vessel (metres)."""

    wall: float
    """Wall thickness measured along the outer wall's normal."""
    base: float
    """Height of the inner floor above y = 0 (thickness of the base)."""
    foot_radius: float
    """Rounding of the outer edge between floor and wall."""
    floor_radius: float
    """Rounding of the inner edge between inner floor and inner wall."""
    punt: float = 0.0
    """Height of the raised centre of the outer bottom (0 = flat)."""


def quad_bezier(p0: np.ndarray, c: np.ndarray, p1: np.ndarray, n: int) -> np.ndarray:
    """(n, 2) points of the quadratic Bezier p0 -> p1 with control c, endpoints included."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - s) ** 2 * p0 + 2 * (1 - s) * s * c + s**2 * p1


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a polyline at (about) uniform arc-length `spacing`, keeping both ends."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(arc[-1] / spacing)) + 1)
    targets = np.linspace(0.0, arc[-1], n)
    return np.stack([np.interp(targets, arc, points[:, k]) for k in range(2)], axis=1)


def inward_normals(points: np.ndarray) -> np.ndarray:
    """Unit normals of an upward polyline (r, y), pointing toward the axis side."""
    tangent = np.gradient(points, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)


def vessel_profile(outer_wall: np.ndarray, section: VesselSection,
                   inner_reference: np.ndarray | None = None, spacing: float = 2e-3) -> np.ndarray:
    """Closed profile of a thick-walled vessel.

    Args:
        outer_wall: (k, 2) outer wall (r, y), y strictly increasing, starting at y = 0; its top
            is where the rounded rim begins.
        section: wall and base dimensions.
        inner_reference: optional outer curve (same y range) whose offset defines the inner wall,
            used when the outer wall carries decorations (a bottle's lip bead) that the inner
            wall should not follow. Defaults to `outer_wall`.
        spacing: target point spacing along the walls.

    Returns:
        (n, 2) profile from the outer bottom pole (0, punt) to the inner floor pole (0, base).
    """
    outer = resample_polyline(np.asarray(outer_wall, float), spacing)
    reference = outer if inner_reference is None else resample_polyline(np.asarray(inner_reference, float), spacing)
    w, b = section.wall, section.base
    inner = reference + w * inward_normals(reference)
    inner[-1, 1] = outer[-1, 1]  # rim cap spans a horizontal chord at the wall top

    # Outer foot: Bezier from the floor into the wall, control at the sharp corner.
    f = section.foot_radius
    corner = np.array([outer[0, 0], 0.0])
    k_foot = int(np.searchsorted(outer[:, 1], f))
    foot = quad_bezier(np.array([corner[0] - f, 0.0]), corner, outer[k_foot], 8)
    bottom_r = np.linspace(0.0, corner[0] - f, 10)[:-1]
    bottom_y = section.punt * 0.5 * (1.0 + np.cos(np.pi * np.clip(bottom_r / (0.6 * (corner[0] - f)), 0, 1)))
    bottom = np.stack([bottom_r, bottom_y], 1)

    # Rim: half circle across the wall top, bulging upward.
    o_top, i_top = outer[-1], inner[-1]
    centre = 0.5 * (o_top + i_top)
    radius = 0.5 * np.linalg.norm(o_top - i_top)
    u = (o_top - centre) / radius
    v = np.array([-u[1], u[0]])
    if v[1] < 0:
        v = -v
    angles = np.linspace(0.0, np.pi, 12)[1:-1]
    rim = centre + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)

    # Inner wall down to the floor fillet; the fillet's control point lies on the wall line at y = b.
    fr = section.floor_radius
    keep = inner[:, 1] >= b + fr
    if keep.sum() < 2:
        raise ValueError("vessel too short for its base and floor rounding")
    inner_kept = inner[keep]
    low = inner_kept[0]
    direction = inner_kept[1] - inner_kept[0]
    direction /= np.linalg.norm(direction)
    ctrl = low + direction * ((b - low[1]) / direction[1])
    if ctrl[0] - fr <= spacing:
        raise ValueError("inner floor rounding wider than the inner floor")
    floor_fillet = quad_bezier(low, ctrl, np.array([ctrl[0] - fr, b]), 8)
    floor_r = np.linspace(ctrl[0] - fr, 0.0, 10)[1:]
    floor = np.stack([floor_r, np.full_like(floor_r, b)], 1)

    profile = np.concatenate([
        bottom, foot, outer[k_foot + 1:], rim, inner_kept[::-1], floor_fillet[1:], floor,
    ])
    profile[0, 0] = 0.0
    profile[-1, 0] = 0.0
    thickness = float(cKDTree(outer).query(inner_kept)[0].min())
    if thickness < 0.8 * w:
        raise ValueError(f"wall too thin after offsetting: {thickness * 1e3:.2f} mm < 0.8 x {w * 1e3:.2f} mm")
    if not is_simple_polygon(profile):
        raise ValueError("vessel cross-section intersects itself")
    return profile


def is_simple_polygon(points: np.ndarray) -> bool:
    """True when the closed polygon through `points` (and its closing edge) does not self-intersect."""
    p = np.asarray(points, float)
    a, b = p, np.roll(p, -1, axis=0)
    n = len(p)
    d = b - a
    # Segment i vs j intersect properly iff the endpoints of each straddle the other's line.
    cross = lambda u, v: u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]  # noqa: E731
    ai, di = a[:, None], d[:, None]
    aj, bj, dj = a[None], b[None], d[None]
    s1 = cross(di, aj - ai) * cross(di, bj - ai)
    s2 = cross(dj, ai - aj) * cross(dj, (ai + di) - aj)
    hit = (s1 < 0) & (s2 < 0)
    idx = np.arange(n)
    adjacent = (np.abs(idx[:, None] - idx[None]) <= 1) | (np.abs(idx[:, None] - idx[None]) == n - 1)
    return not np.any(hit & ~adjacent)
