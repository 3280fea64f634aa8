"""One grasp attempt in a `PhysicsWorld`: pre-grasp, approach, close, lift, shake, success test.

    executor = GraspExecutor(world)
    result = executor.execute(action)     # the scene is left as the attempt ends
    result = executor.trial(action)       # from a saved state; the world is restored afterwards

The approach is kinematic: the open gripper is moved from the pre-grasp pose (10 cm back along
-z) to the grasp pose in 2 mm increments, and any contact with the table or an object aborts it
(nothing moves while the gripper approaches without contact, so no simulation step is needed).
Closing, lifting and shaking are simulated with the gripper driven by its pose constraint. Success:
after the lift and the shake an object touches both fingers and is above the table. Every failure
carries one of `FAILURE_REASONS`. The gripper is removed before `execute` returns and no step is
taken afterwards, so a held object is still in the air: remove it (`world.remove_object`) or let
it drop (`world.settle`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from physics.transforms import quats_from_rotations
from physics.world import PhysicsWorld
from grasping.action import in_workspace, parse_action
from grasping.config import ExecutionConfig, GripperConfig, Workspace
from grasping.gripper import Gripper
from grasping.motions import lift_targets, shake_targets

FAILURE_REASONS = ("out_of_workspace", "collision_on_approach", "empty_grasp", "slipped_on_lift",
                   "dropped_on_shake", "physics_blowup")
"""Why an attempt failed: the pre-grasp pose lies outside the workspace; the gripper touched
something before reaching the grasp pose; the fingers closed on no object; the object was lost
during the lift; the object was lost during the shake; the simulation blew up."""


@dataclass
class GraspResult:
    """Outcome of one grasp attempt."""

    success: bool
    """An object is held above the table, touching both fingers, after the lift and the shake."""
    object_index: int | None
    """World index of the held object (None when nothing is held)."""
    reason: str | None
    """None on success, else one of `FAILURE_REASONS`."""
    width: float
    """Finger opening when the attempt ended (m)."""
    phase: str
    """Last phase entered: "start", "approach", "close", "lift", "shake" or "done"."""
    detail: str = ""
    """Human-readable specifics (what was touched, which object slipped, blow-up values)."""
    blowups: list[str] = field(default_factory=list)
    """Blow-up reports (world.check_blowup), when the reason is "physics_blowup"."""
    steps: int = 0
    """Simulation steps taken."""
    wall_time: float = 0.0
    """Seconds of wall time for the attempt."""

    def as_dict(self) -> dict:
        """JSON-ready dict (for the env's `info["grasp"]`)."""
        return {"success": self.success, "object": self.object_index, "reason": self.reason,
                "width": self.width, "phase": self.phase, "detail": self.detail,
                "blowups": list(self.blowups), "steps": self.steps, "wall_time": self.wall_time}


class _Failure(Exception):
    def __init__(self, reason: str, detail: str = "", blowups: list[str] | None = None):
        super().__init__(reason)
        self.reason, self.detail, self.blowups = reason, detail, blowups or []


class GraspExecutor:
    """Runs grasp attempts with one gripper design in one world."""

    def __init__(self, world: PhysicsWorld, gripper: GripperConfig = GripperConfig(),
                 execution: ExecutionConfig = ExecutionConfig(), workspace: Workspace = Workspace()):
        self.world, self.gripper_config, self.config, self.workspace = world, gripper, execution, workspace

    def trial(self, action) -> GraspResult:
        """`execute` from a saved state, then restore it: the world is exactly as before."""
        parse_action(action, self.workspace, self.gripper_config.max_opening)  # bad input leaves no trace
        state = self.world.save_state()
        try:
            return self.execute(action)
        finally:
            self.world.restore_state(state)
            self.world.discard_state(state)

    def execute(self, action) -> GraspResult:
        """Attempt the grasp of `action` (8,); ValueError on a bad action (see `parse_action`)."""
        T_grasp, width = parse_action(action, self.workspace, self.gripper_config.max_opening)
        start = time.perf_counter()
        run = _Attempt(self.world, self.gripper_config, self.config)
        try:
            run.check_blowup()
            T_pre = T_grasp.copy()
            T_pre[:3, 3] -= self.config.pregrasp_distance * T_grasp[:3, 2]
            if not in_workspace(T_pre[:3, 3], self.workspace):
                raise _Failure("out_of_workspace", f"pre-grasp position {np.round(T_pre[:3, 3], 3).tolist()}")
            run.approach(T_pre, T_grasp, width)
            run.close()
            run.lift(T_grasp)
            held = run.shake()
            result = GraspResult(True, held, None, run.width(), "done", f"holding object {held}")
        except _Failure as failure:
            result = GraspResult(False, None, failure.reason, run.width(), run.phase, failure.detail, failure.blowups)
        finally:
            run.remove_gripper()
        result.steps, result.wall_time = run.steps, time.perf_counter() - start
        return result


def execute_grasp(world: PhysicsWorld, action, gripper: GripperConfig = GripperConfig(),
                  execution: ExecutionConfig = ExecutionConfig(), workspace: Workspace = Workspace()) -> GraspResult:
    """Function form of `GraspExecutor(world, ...).execute(action)`."""
    return GraspExecutor(world, gripper, execution, workspace).execute(action)


class _Attempt:
    """The state of one attempt; each phase raises `_Failure` or returns."""

    def __init__(self, world: PhysicsWorld, gripper: GripperConfig, config: ExecutionConfig):
        self.world, self.gripper_config, self.config = world, gripper, config
        self.gripper: Gripper | None = None
        self.phase, self.steps, self.candidates = "start", 0, []
        self.T_top = np.eye(4)

    def width(self) -> float:
        return self.gripper.width() if self.gripper is not None else 0.0

    def remove_gripper(self) -> None:
        if self.gripper is not None:
            self.gripper.remove()
            self.gripper = None

    def check_blowup(self) -> None:
        found = self.world.check_blowup()
        if found:
            raise _Failure("physics_blowup", "; ".join(map(str, found)), [str(b) for b in found])

    def _step(self, n: int = 1) -> None:
        for _ in range(n):
            self.world.step()
            self.steps += 1
            if self.steps % self.config.blowup_check_every == 0:
                self.check_blowup()

    def _touched(self) -> str | None:
        """What the gripper touches ("table" or "object i"), None if nothing."""
        d = self.config.contact_distance
        if self.gripper.near(self.world.table_id, d):
            return "table"
        for i in self.world.active_indices():
            if self.gripper.near(self.world.body_id(i), d):
                return f"object {i}"
        return None

    def approach(self, T_pre: np.ndarray, T_grasp: np.ndarray, width: float) -> None:
        self.phase = "approach"
        self.gripper = Gripper(self.world.client, T_pre, width, self.gripper_config)
        distance = self.config.pregrasp_distance
        n = max(1, int(np.ceil(distance / self.config.approach_step)))
        for k in range(n + 1):
            T = T_grasp.copy()
            T[:3, 3] -= (1.0 - k / n) * distance * T_grasp[:3, 2]
            self.gripper.teleport(T)
            touched = self._touched()
            if touched is not None:
                where = "at the pre-grasp pose" if k == 0 else f"{(1.0 - k / n) * distance * 100:.1f} cm before the grasp pose"
                raise _Failure("collision_on_approach", f"touched {touched} {where}")

    def _both_fingers(self) -> list[int]:
        return [i for i in self.world.active_indices() if all(self.gripper.finger_contacts(self.world.body_id(i)))]

    def close(self) -> None:
        self.phase = "close"
        self.gripper.close()
        dt = self.world.config.time_step
        limit, quiet = int(round(self.config.close_time / dt)), 0
        for k in range(0, limit, 4):
            self._step(4)
            quiet = quiet + 1 if np.all(np.abs(self.gripper.finger_speeds()) < 2e-3) else 0
            if quiet >= 3 and k >= 12:
                break
        self.candidates = self._both_fingers()
        if self.gripper.width() < self.config.empty_width or not self.candidates:
            raise _Failure("empty_grasp", f"fingers closed to {self.gripper.width() * 1000:.1f} mm "
                           "without an object between them")

    def _held(self) -> int | None:
        """The first object touching both fingers, clear of the table by `min_clearance`, or None."""
        for i in self._both_fingers():
            if (not self.world.object_touches_table(i)
                    and self.world.object_lowest_point(i) >= self.config.min_clearance):
                return i
        return None

    def _follow(self, targets: list[np.ndarray]) -> None:
        quats = quats_from_rotations(np.stack([T[:3, :3] for T in targets]))  # one call, not one per step
        for T, quat in zip(targets, quats):
            self.gripper.set_target(T, quat)
            self._step()

    def lift(self, T_grasp: np.ndarray) -> None:
        self.phase = "lift"
        dt = self.world.config.time_step
        targets = lift_targets(T_grasp, self.config.lift_height, self.config.lift_time, dt)
        self._follow(targets)
        self.T_top = targets[-1]
        self._step(int(round(self.config.hold_time / dt)))
        if self._held() is None:
            raise _Failure("slipped_on_lift", f"object(s) {self.candidates} not held after the lift")

    def shake(self) -> int:
        self.phase = "shake"
        dt = self.world.config.time_step
        self._follow(shake_targets(self.T_top, self.config.shake, dt))
        self._step(int(round(self.config.hold_time / dt)))
        held = self._held()
        if held is None:
            raise _Failure("dropped_on_shake", f"object(s) {self.candidates} not held after the shake")
        self.phase = "done"
        return held
