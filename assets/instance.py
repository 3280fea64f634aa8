"""Glass assets: procedural instances as pure functions of (category, split, index)."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import trimesh

from assets.categories import GLASS_DENSITY, check_category, check_split
from assets.generators import Shape, bottle, cup, mug

GENERATORS = {"bottle": bottle, "cup": cup, "mug": mug}
MAX_DRAWS = 50


@dataclass(frozen=True, eq=False)
class GlassAsset:
    """A closed glass solid in its canonical (NOCS) frame.

    Frame (docs/design.md §nocs): origin at the centre of the tight bounding box, y up (axis of revolution),
    a mug's handle along +x. Units: metres.
    """

    category: str
    split: str
    """"train", "test" or "external"."""
    index: int
    name: str
    vertices: np.ndarray
    """(V, 3) float64, canonical frame."""
    faces: np.ndarray
    """(F, 3) int64, outward-oriented."""
    part_labels: np.ndarray
    """(F,) uint8: 0 body, 1 handle."""
    params: dict = field(default_factory=dict)
    """Generator parameters (procedural) or load options (external)."""

    @property
    def extents(self) -> np.ndarray:
        """(3,) tight box size (dx, dy, dz) in metres."""
        return self.vertices.max(0) - self.vertices.min(0)

    @property
    def nocs_scale(self) -> float:
        """NOCS scale s = box diagonal (m); q = x / s + 0.5."""
        return float(np.linalg.norm(self.extents))

    @property
    def mesh(self) -> trimesh.Trimesh:
        """The solid as a trimesh (not processed: vertex order kept)."""
        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    @property
    def volume(self) -> float:
        """Glass volume (m^3)."""
        return float(self.mesh.volume)

    @property
    def mass(self) -> float:
        """Mass (kg) at the density of soda-lime glass."""
        return self.volume * GLASS_DENSITY

    @property
    def mesh_hash(self) -> str:
        """sha256 of the vertex and face bytes: identifies the exact geometry."""
        h = hashlib.sha256(np.ascontiguousarray(self.vertices).tobytes())
        h.update(np.ascontiguousarray(self.faces).tobytes())
        return h.hexdigest()

    def to_nocs(self, points: np.ndarray) -> np.ndarray:
        """Map canonical-frame points (..., 3) to NOCS (..., 3) in [0, 1]^3."""
        return np.asarray(points) / self.nocs_scale + 0.5

    def sample_surface(self, n: int, seed: int = 0) -> np.ndarray:
        """(n, 3) area-uniform surface points in the canonical frame, deterministic by seed."""
        tri = self.vertices[self.faces]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        rng = np.random.default_rng(seed)
        idx = rng.choice(len(tri), size=n, p=area / area.sum())
        u, v = rng.random((2, n))
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        t = tri[idx]
        return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def instance_seed(category: str, split: str, index: int) -> int:
    """Stable 64-bit seed of one procedural instance."""
    digest = hashlib.sha256(f"transparent-grasp/{category}/{split}/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def canonicalize(shape: Shape) -> Shape:
    """Translate so the tight bounding box is centred at the origin."""
    centre = 0.5 * (shape.vertices.max(0) + shape.vertices.min(0))
    return Shape(shape.vertices - centre, shape.faces, shape.part_labels)


def instance_name(category: str, split: str, index: int) -> str:
    """The name of procedural instance (category, split, index), e.g. "mug-test-003"."""
    return f"{category}-{split}-{index:03d}"


@lru_cache(maxsize=256)
def make_asset(category: str, split: str, index: int) -> GlassAsset:
    """Procedural instance `index` of `category` in `split`: a pure, cached function.

    Parameters are drawn from a generator seeded by (category, split, index); a draw that gives an
    invalid solid is followed by the next draw of the same stream, so the result stays
    deterministic.
    """
    check_category(category)
    check_split(split)
    if index < 0:
        raise ValueError(f"instance index must be >= 0, got {index}")
    module = GENERATORS[category]
    rng = np.random.default_rng(instance_seed(category, split, index))
    errors = []
    for _ in range(MAX_DRAWS):
        params = module.sample_params(rng)
        try:
            shape = canonicalize(module.build(params))
        except ValueError as err:
            errors.append(str(err))
            continue
        for arr in (shape.vertices, shape.faces, shape.part_labels):
            arr.setflags(write=False)
        return GlassAsset(category, split, index, instance_name(category, split, index),
                          shape.vertices, shape.faces, shape.part_labels, params)
    raise RuntimeError(f"no valid {category} after {MAX_DRAWS} draws: {errors[-3:]}")
