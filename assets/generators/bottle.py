"""Glass bottles: body, shoulder of varied profile, neck and a beaded lip."""
from __future__ import annotations

import numpy as np

from assets.generators import Shape, uniform
from assets.profiles import VesselSection, vessel_profile
from assets.revolve import revolve_profile


def sample_params(rng: np.random.Generator) -> dict:
    """Draw bottle parameters (metres; exponents unitless)."""
    height = uniform(rng, 0.15, 0.26)
    body_radius = uniform(rng, 0.023, 0.034)
    return {
        "height": height,
        "body_radius": body_radius,
        "body_taper": uniform(rng, -0.08, 0.05),          # radius change over the body, relative
        "shoulder_start": uniform(rng, 0.45, 0.70),       # fraction of height
        "shoulder_length": uniform(rng, 0.10, 0.24),      # fraction of height
        "shoulder_sharpness": uniform(rng, 1.3, 3.5),     # sigmoid exponent (1 = conical)
        "shoulder_skew": uniform(rng, 0.6, 1.6),          # <1 high round shoulder, >1 sloped
        "neck_radius": uniform(rng, 0.009, min(0.016, 0.6 * body_radius)),
        "lip_height": uniform(rng, 0.004, 0.009),
        "lip_bulge": uniform(rng, 0.0008, 0.0025),
        "wall": uniform(rng, 0.0015, 0.003),
        "base": uniform(rng, 0.005, 0.010),
        "punt": uniform(rng, 0.0, 0.003),
    }


def outer_radius(params: dict, y: np.ndarray, with_lip: bool = True) -> np.ndarray:
    """Outer radius at heights y (m)."""
    h, rb, rn = params["height"], params["body_radius"], params["neck_radius"]
    ys = params["shoulder_start"] * h
    ye = ys + params["shoulder_length"] * h
    body = rb * (1.0 + params["body_taper"] * np.clip(y / ys, 0.0, 1.0))
    rb_top = rb * (1.0 + params["body_taper"])
    u = np.clip((y - ys) / (ye - ys), 0.0, 1.0) ** params["shoulder_skew"]
    a = params["shoulder_sharpness"]
    s = u**a / (u**a + (1.0 - u) ** a)
    r = np.where(y <= ys, body, rb_top - (rb_top - rn) * s)
    if with_lip:
        lip0 = h - params["lip_height"]
        v = np.clip((y - lip0) / params["lip_height"], 0.0, 1.0)
        r = r + params["lip_bulge"] * np.sin(np.pi * np.minimum(1.0, 1.15 * v)) ** 2
    return r


def build(params: dict, segments: int = 64) -> Shape:
    """Closed bottle solid standing on y = 0."""
    h, w = params["height"], params["wall"]
    y = np.linspace(0.0, h - 0.5 * w, 400)
    outer = np.stack([outer_radius(params, y), y], 1)
    reference = np.stack([outer_radius(params, y, with_lip=False), y], 1)
    section = VesselSection(wall=w, base=params["base"], foot_radius=0.004,
                            floor_radius=0.004, punt=params["punt"])
    if params["neck_radius"] - w < 0.004:
        raise ValueError("neck bore narrower than 8 mm")
    profile = vessel_profile(outer, section, inner_reference=reference)
    vertices, faces = revolve_profile(profile, segments)
    return Shape(vertices, faces, np.zeros(len(faces), np.uint8))
