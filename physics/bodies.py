"""PyBullet bodies for the table and the glass objects, and the canonical-frame bookkeeping.

PyBullet reports and sets a body's pose at its inertial frame (the centre of mass), not at the
frame its collision shape was given in. Each object body is built with its collision mesh in the
asset's canonical frame and its inertial frame at the glass's true centre of mass `com`
(canonical coordinates, axes parallel to the canonical axes), so

    T_world_com = T_world_object @ [I | com]        and back    T_world_object = T_world_com @ [I | -com].

`canonical_pose` / `set_canonical_pose` do that conversion; everything outside this file only
sees canonical-frame poses.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pybullet as p
from scipy.spatial import ConvexHull

from assets import GlassAsset, collision_mesh
from physics.config import PhysicsConfig
from physics.transforms import pose_from_pos_quat, pos_quat_from_pose


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body data of one glass asset (canonical frame)."""

    mass: float
    """kg."""
    com: np.ndarray
    """(3,) centre of mass in the canonical frame (m)."""
    inertia_diagonal: np.ndarray
    """(3,) moments of inertia about the centre of mass along the canonical axes (kg m^2);
    off-diagonal terms (small, from a mug's handle) are dropped."""
    hull_vertices: np.ndarray
    """(H, 3) vertices of the convex hull (canonical frame): the lowest point of the object in any
    pose is the lowest of these."""


@lru_cache(maxsize=512)
def _mass_properties(asset: GlassAsset) -> MassProperties:
    mesh = asset.mesh
    mass = asset.mass
    inertia = np.asarray(mesh.moment_inertia) * (mass / mesh.mass)
    hull = asset.vertices[ConvexHull(asset.vertices).vertices]
    return MassProperties(mass, np.asarray(mesh.center_mass, float), np.diag(inertia).copy(), hull)


def mass_properties(asset: GlassAsset) -> MassProperties:
    """Mass, centre of mass, principal moments and hull vertices of `asset` (cached per asset)."""
    return _mass_properties(asset)


def create_table(client: int, config: PhysicsConfig) -> int:
    """A static box whose top face is the plane z = 0; returns its body id."""
    hx, hy = config.table_half_size
    half = [hx, hy, 0.5 * config.table_thickness]
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    body = p.createMultiBody(0.0, shape, basePosition=[0.0, 0.0, -half[2]], physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=config.table_friction, restitution=config.glass_restitution,
                     physicsClientId=client)
    return body


def create_object_body(client: int, asset: GlassAsset, T_world_object: np.ndarray, config: PhysicsConfig) -> int:
    """A dynamic body of `asset` (V-HACD collision hulls, true mass and inertia) at a canonical pose."""
    props = mass_properties(asset)
    shape = p.createCollisionShape(p.GEOM_MESH, fileName=str(collision_mesh(asset).path), physicsClientId=client)
    if shape < 0:
        raise RuntimeError(f"PyBullet could not load the collision mesh of {asset.name}")
    body = p.createMultiBody(props.mass, shape, baseInertialFramePosition=props.com.tolist(),
                             physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=config.glass_friction, restitution=config.glass_restitution,
                     rollingFriction=config.glass_rolling_friction, spinningFriction=config.glass_spinning_friction,
                     localInertiaDiagonal=props.inertia_diagonal.tolist(),
                     activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=client)
    set_canonical_pose(client, body, props.com, T_world_object)
    return body


def canonical_pose(client: int, body: int, com: np.ndarray) -> np.ndarray:
    """(4, 4) world pose of the body's canonical frame."""
    pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=client)
    T = pose_from_pos_quat(pos, quat)
    T[:3, 3] -= T[:3, :3] @ com
    return T


def set_canonical_pose(client: int, body: int, com: np.ndarray, T_world_object: np.ndarray) -> None:
    """Teleport the body so that its canonical frame is at `T_world_object`, at rest."""
    T_com = np.array(T_world_object, float)
    T_com[:3, 3] = T_com[:3, 3] + T_com[:3, :3] @ com
    pos, quat = pos_quat_from_pose(T_com)
    p.resetBasePositionAndOrientation(body, pos.tolist(), quat.tolist(), physicsClientId=client)
    p.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=client)


def lowest_point(hull_vertices: np.ndarray, T_world_object: np.ndarray) -> float:
    """World z of the lowest point of an object (its hull vertices) at a canonical pose."""
    return float((hull_vertices @ T_world_object[2, :3] + T_world_object[2, 3]).min())
