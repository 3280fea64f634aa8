"""Glass cups: tapered tumblers with a thick base and a rounded rim."""
from __future__ import annotations

import numpy as np

from assets.generators import Shape, uniform
from assets.profiles import VesselSection, vessel_profile
from assets.revolve import revolve_profile


def sample_params(rng: np.random.Generator) -> dict:
    """Draw tumbler parameters (metres)."""
    bottom = uniform(rng, 0.023, 0.031)
    return {
        "height": uniform(rng, 0.07, 0.13),
        "bottom_radius": bottom,
        "top_radius": uniform(rng, max(bottom * 1.03, 0.027), min(bottom * 1.32, 0.037)),
        "belly": uniform(rng, -0.002, 0.003),     # radial bulge at mid-height (m)
        "wall": uniform(rng, 0.0015, 0.003),
        "base": uniform(rng, 0.006, 0.016),
    }


def outer_radius(params: dict, y: np.ndarray) -> np.ndarray:
    """Outer radius at heights y (m): linear taper plus a half-sine belly."""
    t = y / params["height"]
    return (params["bottom_radius"] + (params["top_radius"] - params["bottom_radius"]) * t
            + params["belly"] * np.sin(np.pi * t))


def build(params: dict, segments: int = 64) -> Shape:
    """Closed cup solid standing on y = 0."""
    h, w = params["height"], params["wall"]
    y = np.linspace(0.0, h - 0.5 * w, 200)
    outer = np.stack([outer_radius(params, y), y], 1)
    section = VesselSection(wall=w, base=params["base"], foot_radius=0.003, floor_radius=0.005)
    vertices, faces = revolve_profile(vessel_profile(outer, section), segments)
    return Shape(vertices, faces, np.zeros(len(faces), np.uint8))
