"""The floating parallel-jaw gripper: a palm and two coupled prismatic fingers in one PyBullet body.

The body's base frame is the TCP frame (z = approach, x = closing line, origin between the pads),
so the pose driving constraint and `tcp_pose` need no offsets. Finger A slides along +x, finger B
along -x; joint value q is the distance of a finger's pad from the TCP, so the opening is
q_A + q_B. A gear constraint (ratio -1 between the mirrored joints) couples them, as on a Franka
hand, and both are driven by velocity motors with a force limit. The base's inertial frame sits at
the TCP: the hand is held by a 300 N fixed constraint, so its own mass distribution barely matters.
"""
from __future__ import annotations

import numpy as np
import pybullet as p

from physics.transforms import pose_from_pos_quat, pos_quat_from_pose
from grasping.config import GripperConfig

FINGER_A, FINGER_B = 0, 1
"""Link indices of the two fingers."""


def _box(client: int, size, centre) -> int:
    half = [0.5 * s for s in size]
    return p.createCollisionShape(p.GEOM_BOX, halfExtents=half, collisionFramePosition=list(centre),
                                  physicsClientId=client)


class Gripper:
    """A gripper body in a PyBullet client, posed by a fixed constraint; remove it with `remove`."""

    def __init__(self, client: int, T_world_tcp: np.ndarray, width: float,
                 config: GripperConfig = GripperConfig()):
        self.client, self.config = client, config
        self._last_rotation: tuple[np.ndarray, np.ndarray] | None = None
        c = config
        palm_z = -(c.finger_back + 0.5 * c.palm_size[2])
        finger_z = c.tip_beyond_tcp - 0.5 * c.finger_length
        finger_size = (c.finger_thickness, c.finger_width, c.finger_length)
        palm = _box(client, c.palm_size, (0.0, 0.0, palm_z))
        finger_a = _box(client, finger_size, (0.5 * c.finger_thickness, 0.0, finger_z))
        finger_b = _box(client, finger_size, (-0.5 * c.finger_thickness, 0.0, finger_z))
        pos, quat = pos_quat_from_pose(T_world_tcp)
        self.body = p.createMultiBody(
            c.palm_mass, palm, basePosition=pos.tolist(), baseOrientation=quat.tolist(),
            linkMasses=[c.finger_mass, c.finger_mass], linkCollisionShapeIndices=[finger_a, finger_b],
            linkVisualShapeIndices=[-1, -1], linkPositions=[[0, 0, 0], [0, 0, 0]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]], linkInertialFramePositions=[[0, 0, 0], [0, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]], linkParentIndices=[0, 0],
            linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_PRISMATIC], linkJointAxis=[[1, 0, 0], [-1, 0, 0]],
            physicsClientId=client)
        for link in (FINGER_A, FINGER_B):
            p.changeDynamics(self.body, link, lateralFriction=c.pad_friction, spinningFriction=c.pad_spinning_friction,
                             jointLowerLimit=0.0, jointUpperLimit=0.5 * c.max_opening, physicsClientId=client)
        p.changeDynamics(self.body, -1, lateralFriction=c.pad_friction, physicsClientId=client)
        self.gear = p.createConstraint(self.body, FINGER_A, self.body, FINGER_B, p.JOINT_GEAR, [1, 0, 0],
                                       [0, 0, 0], [0, 0, 0], physicsClientId=client)
        p.changeConstraint(self.gear, gearRatio=-1, erp=0.2, maxForce=2 * c.grip_force, physicsClientId=client)
        self.pose_constraint = p.createConstraint(self.body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                                  pos.tolist(), childFrameOrientation=quat.tolist(),
                                                  physicsClientId=client)
        self.set_target(T_world_tcp)
        self.set_width(width)

    # ------------------------------------------------------------------ pose
    def tcp_pose(self) -> np.ndarray:
        """(4, 4) world pose of the TCP."""
        pos, quat = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        return pose_from_pos_quat(pos, quat)

    def set_target(self, T_world_tcp: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Move the pose constraint's target; the body follows when the simulation steps. `quat`
        (x y z w, w >= 0), when given, is the target rotation's quaternion, computed beforehand."""
        pos, quat = self._pos_quat(T_world_tcp, quat)
        p.changeConstraint(self.pose_constraint, jointChildPivot=pos.tolist(), jointChildFrameOrientation=quat.tolist(),
                           maxForce=self.config.pose_max_force, physicsClientId=self.client)

    def teleport(self, T_world_tcp: np.ndarray) -> None:
        """Put the gripper (and its constraint target) at a pose instantly, at rest."""
        pos, quat = self._pos_quat(T_world_tcp)
        p.resetBasePositionAndOrientation(self.body, pos.tolist(), quat.tolist(), physicsClientId=self.client)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        self.set_target(T_world_tcp, quat)

    def _pos_quat(self, T_world_tcp: np.ndarray, quat: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of a TCP pose; the quaternion is `quat` when given, else the last
        one when the rotation has not changed (the approach and the lift move the position only)."""
        T = np.asarray(T_world_tcp, float)
        if quat is None and self._last_rotation is not None and np.array_equal(T[:3, :3], self._last_rotation[0]):
            return T[:3, 3], self._last_rotation[1]
        if quat is None:
            quat = pos_quat_from_pose(T)[1]
        self._last_rotation = (T[:3, :3].copy(), np.asarray(quat, float))
        return T[:3, 3], self._last_rotation[1]

    # --------------------------------------------------------------- fingers
    def width(self) -> float:
        """Current pad-to-pad opening (m)."""
        states = p.getJointStates(self.body, [FINGER_A, FINGER_B], physicsClientId=self.client)
        return float(states[0][0] + states[1][0])

    def finger_speeds(self) -> np.ndarray:
        """(2,) joint speeds of the fingers (m/s, positive = opening)."""
        states = p.getJointStates(self.body, [FINGER_A, FINGER_B], physicsClientId=self.client)
        return np.array([states[0][1], states[1][1]])

    def set_width(self, width: float) -> None:
        """Open the fingers to `width` instantly and hold them there (position drive)."""
        half = 0.5 * float(np.clip(width, 0.0, self.config.max_opening))
        for link in (FINGER_A, FINGER_B):
            p.resetJointState(self.body, link, half, 0.0, physicsClientId=self.client)
        p.setJointMotorControlArray(self.body, [FINGER_A, FINGER_B], p.POSITION_CONTROL, targetPositions=[half, half],
                                    forces=[self.config.grip_force] * 2, physicsClientId=self.client)

    def close(self) -> None:
        """Drive both fingers inward at `close_speed`, each with at most `grip_force`."""
        c = self.config
        p.setJointMotorControlArray(self.body, [FINGER_A, FINGER_B], p.VELOCITY_CONTROL,
                                    targetVelocities=[-c.close_speed] * 2, forces=[c.grip_force] * 2,
                                    physicsClientId=self.client)

    # -------------------------------------------------------------- contacts
    def finger_contacts(self, body: int) -> tuple[bool, bool]:
        """Whether `body` touches finger A and finger B."""
        return tuple(bool(p.getContactPoints(self.body, body, linkIndexA=link, physicsClientId=self.client))
                     for link in (FINGER_A, FINGER_B))

    def near(self, body: int, distance: float) -> bool:
        """Whether any part of the gripper is within `distance` of `body` (no stepping needed)."""
        return bool(p.getClosestPoints(self.body, body, distance, physicsClientId=self.client))

    def remove(self) -> None:
        """Delete the gripper and its constraints from the world."""
        for constraint in (self.gear, self.pose_constraint):
            p.removeConstraint(constraint, physicsClientId=self.client)
        p.removeBody(self.body, physicsClientId=self.client)
