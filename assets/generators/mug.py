"""Glass mugs: a thick-walled body and a swept handle of varied shape, fused into one solid."""
from __future__ import annotations

import numpy as np
import trimesh

from assets.generators import Shape, uniform
from assets.profiles import VesselSection, vessel_profile
from assets.revolve import revolve_profile
from assets.sweep import sweep_tube


def sample_params(rng: np.random.Generator) -> dict:
    """Draw mug parameters (metres; the handle's squareness exponent is unitless)."""
    height = uniform(rng, 0.075, 0.11)
    return {
        "height": height,
        "radius": uniform(rng, 0.028, 0.034),
        "taper": uniform(rng, -0.06, 0.08),          # radius change bottom -> top, relative
        "belly": uniform(rng, -0.001, 0.003),
        "wall": uniform(rng, 0.0025, 0.004),
        "base": uniform(rng, 0.005, 0.010),
        "handle_top": uniform(rng, 0.70, 0.88),       # attachment heights, fractions of height
        "handle_bottom": uniform(rng, 0.15, 0.40),
        "handle_reach_top": uniform(rng, 0.018, 0.032),
        "handle_reach_bottom": uniform(rng, 0.014, 0.032),
        "handle_squareness": uniform(rng, 1.6, 4.0),  # superellipse exponent: 2 round, 4 D-shaped
        "handle_thickness": uniform(rng, 0.0035, 0.0060),  # half-size in the handle plane
        "handle_width": uniform(rng, 0.0040, 0.0070),      # half-size across the handle plane
    }


def outer_radius(params: dict, y: np.ndarray) -> np.ndarray:
    """Outer body radius at heights y (m)."""
    t = np.asarray(y) / params["height"]
    return params["radius"] * (1.0 + params["taper"] * t) + params["belly"] * np.sin(np.pi * t)


def handle_path(params: dict, points: int = 48) -> np.ndarray:
    """(k, 3) handle centre line in the z = 0 plane, both ends buried half-way into the wall."""
    h, w = params["height"], params["wall"]
    y_top, y_bot = params["handle_top"] * h, params["handle_bottom"] * h
    phi = np.linspace(np.pi / 2, -np.pi / 2, points)
    e = params["handle_squareness"]
    centre_y, half_span = 0.5 * (y_top + y_bot), 0.5 * (y_top - y_bot)
    y = centre_y + half_span * np.sign(np.sin(phi)) * np.abs(np.sin(phi)) ** (2 / e)
    blend = 0.5 * (1 + np.sin(phi))
    reach = params["handle_reach_bottom"] + (params["handle_reach_top"] - params["handle_reach_bottom"]) * blend
    x = outer_radius(params, y) + reach * np.abs(np.cos(phi)) ** (2 / e)
    inset_top = outer_radius(params, y_top) - 0.5 * w
    inset_bot = outer_radius(params, y_bot) - 0.5 * w
    path = np.concatenate([[[inset_top, y_top]], np.stack([x, y], 1)[1:-1], [[inset_bot, y_bot]]])
    # Straight stubs from the wall make the tube leave it perpendicularly.
    stub_top = np.stack([np.linspace(inset_top, x[1], 4)[1:-1], np.full(2, y_top)], 1)
    stub_bot = np.stack([np.linspace(x[-2], inset_bot, 4)[1:-1], np.full(2, y_bot)], 1)
    path = np.concatenate([path[:1], stub_top, path[1:-1], stub_bot, path[-1:]])
    return np.concatenate([path, np.zeros((len(path), 1))], 1)


def build(params: dict, segments: int = 64) -> Shape:
    """Closed mug solid standing on y = 0, handle toward +x."""
    h, w = params["height"], params["wall"]
    if params["handle_top"] * h - params["handle_bottom"] * h < 0.03:
        raise ValueError("handle span shorter than 3 cm")
    if 2 * params["handle_width"] >= 0.9 * params["radius"]:
        raise ValueError("handle wider than the body can carry")
    y = np.linspace(0.0, h - 0.5 * w, 200)
    outer = np.stack([outer_radius(params, y), y], 1)
    section = VesselSection(wall=w, base=params["base"], foot_radius=0.003, floor_radius=0.005)
    body_v, body_f = revolve_profile(vessel_profile(outer, section), segments)
    handle_v, handle_f = sweep_tube(handle_path(params), params["handle_thickness"], params["handle_width"])
    body = trimesh.Trimesh(body_v, body_f, process=False)
    handle = trimesh.Trimesh(handle_v, handle_f, process=False)
    fused = trimesh.boolean.union([body, handle], engine="manifold")
    if not fused.is_watertight or fused.body_count != 1:
        raise ValueError("handle did not fuse into one watertight solid with the body")
    vertices = np.asarray(fused.vertices, np.float64)
    faces = np.asarray(fused.faces, np.int64)
    centroid = vertices[faces].mean(axis=1)
    radial = np.hypot(centroid[:, 0], centroid[:, 2])
    handle_mask = (centroid[:, 0] > 0) & (radial > outer_radius(params, centroid[:, 1]) + 2e-4)
    return Shape(vertices, faces, handle_mask.astype(np.uint8))
