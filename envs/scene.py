"""Scene descriptions for the renderer: placed glass objects, environment, lights, stereo rig.

A `SceneSpec` is plain data; `sample_environment` draws the appearance (textures, lights, glass
material) from the env's generator so that one seed fixes the whole image.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from assets import GlassAsset
from envs.camera import StereoRig
from envs.textures import KINDS, TextureSpec


@dataclass(frozen=True)
class GlassMaterial:
    """Closed dielectric glass."""

    ior: float = 1.5
    """Interior index of refraction (exterior: air)."""
    roughness: float = 0.0
    """GGX alpha; used only when the renderer is configured with rough glass."""
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Specular transmittance per channel (1 = clear)."""


@dataclass(frozen=True)
class PlacedObject:
    """A glass asset at a pose in the world."""

    asset: GlassAsset
    T_world_object: np.ndarray
    """(4, 4) pose of the asset's canonical frame."""
    material: GlassMaterial = GlassMaterial()

    def world_vertices(self) -> np.ndarray:
        """(V, 3) vertices in the world frame."""
        return self.asset.vertices @ self.T_world_object[:3, :3].T + self.T_world_object[:3, 3]


@dataclass(frozen=True)
class AreaLight:
    """A rectangular area light facing down toward the table."""

    centre: tuple[float, float, float]
    size: float
    """Side length (m)."""
    radiance: tuple[float, float, float]


@dataclass(frozen=True)
class Environment:
    """Everything around the objects."""

    table: TextureSpec
    table_uv_scale: float
    """Texture repeats per metre of table."""
    backdrop: TextureSpec
    backdrop_distance: float
    """Distance of the backdrop wall behind the table centre, seen from the camera (m)."""
    envmap: TextureSpec
    envmap_scale: float
    lights: tuple[AreaLight, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class SceneSpec:
    """One scene to render."""

    objects: tuple[PlacedObject, ...]
    rig: StereoRig
    environment: Environment
    seed: int = 0
    """Seed of the Monte-Carlo sampler (and the IR sensor noise)."""


@dataclass(frozen=True)
class AppearanceSampling:
    """Ranges for the randomised appearance."""

    ior: tuple[float, float] = (1.45, 1.55)
    max_roughness: float = 0.0
    """Upper bound of the GGX alpha drawn per object (0 = perfectly smooth glass)."""
    max_tint: float = 0.08
    """Largest per-channel absorption of the glass tint."""
    light_count: tuple[int, int] = (1, 2)
    light_radiance: tuple[float, float] = (6.0, 20.0)
    envmap_scale: tuple[float, float] = (0.4, 1.2)


def _texture(rng: np.random.Generator, kinds=KINDS) -> TextureSpec:
    tint = tuple(float(c) for c in rng.uniform(0.75, 1.0, 3))
    return TextureSpec(str(rng.choice(kinds)), int(rng.integers(2**31)), tint, float(rng.uniform(0.6, 1.0)))


def sample_material(rng: np.random.Generator, sampling: AppearanceSampling = AppearanceSampling()) -> GlassMaterial:
    """A random glass material."""
    tint = 1.0 - sampling.max_tint * rng.random() * rng.dirichlet(np.ones(3))
    return GlassMaterial(float(rng.uniform(*sampling.ior)), float(rng.uniform(0, sampling.max_roughness)),
                         tuple(float(c) for c in tint))


def sample_environment(rng: np.random.Generator, sampling: AppearanceSampling = AppearanceSampling()) -> Environment:
    """Random table, backdrop, environment map and area lights."""
    lights = []
    for _ in range(int(rng.integers(sampling.light_count[0], sampling.light_count[1] + 1))):
        angle, radius = rng.uniform(0, 2 * np.pi), rng.uniform(0.0, 0.6)
        colour = 1.0 - 0.15 * rng.dirichlet(np.ones(3))
        power = rng.uniform(*sampling.light_radiance)
        lights.append(AreaLight((float(radius * np.cos(angle)), float(radius * np.sin(angle)), float(rng.uniform(0.9, 1.6))),
                                float(rng.uniform(0.3, 0.8)), tuple(float(power * c) for c in colour)))
    return Environment(table=_texture(rng), table_uv_scale=float(rng.uniform(0.8, 4.0)),
                       backdrop=_texture(rng), backdrop_distance=float(rng.uniform(0.5, 1.2)),
                       envmap=_texture(rng), envmap_scale=float(rng.uniform(*sampling.envmap_scale)),
                       lights=tuple(lights))
