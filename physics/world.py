"""The PyBullet world of one env: a table, glass objects dropped and settled, saved states.

    world = PhysicsWorld()                       # one headless (DIRECT) client
    report = world.reset(assets, rng)           # drop from random poses, settle until static
    world.object_pose(i)                        # (4, 4) world pose of object i's canonical frame
    state = world.save_state(); ...; world.restore_state(state)   # exact re-trials
    world.remove_object(i); world.check_blowup(); world.close()

Objects keep their index for the whole episode (index i = the i-th asset given to `reset`); a
removed object's index stays unused. Identical calls on a fresh world give bit-identical results:
`reset` rebuilds the simulation from scratch (`resetSimulation`), so its outcome depends only on
the assets and the generator, not on what the world did before.

Scene problems: after settling, an object that left the table, rests on another object
(lowest point above `DropConfig.stacked_height`) or is still moving makes `reset` drop the whole
scene again from new random poses (drawn from the same generator), up to `DropConfig.max_attempts`
times; if the last attempt still has problems, `reset` returns them in `SettleReport.problems`
(never silently).
"""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as p

from assets import GlassAsset
from physics.bodies import (canonical_pose, create_object_body, create_table, lowest_point,
                                 mass_properties, set_canonical_pose)
from physics.config import DropConfig, PhysicsConfig, SettleConfig
from physics.placement import sample_drop_poses
from physics.transforms import pos_quat_from_pose


@dataclass(frozen=True)
class Blowup:
    """One sign of a physics blow-up."""

    index: int
    """Object index."""
    kind: str
    """"linear_speed", "angular_speed", "below_table" or "not_finite"."""
    value: float
    """The offending speed (m/s, rad/s) or height (m)."""

    def __str__(self) -> str:
        return f"object {self.index}: {self.kind} = {self.value:.4g}"


@dataclass
class SettleReport:
    """Outcome of dropping and settling a scene."""

    settled: bool
    """Whether every object came to rest before `SettleConfig.max_steps`."""
    steps: int
    """Simulation steps of the last settling run."""
    attempts: int = 1
    """Scene drops made by `reset` (1 = the first drop was fine)."""
    problems: list[str] = field(default_factory=list)
    """What is wrong with the final scene ([] = nothing): off the table, stacked, moving, blow-up."""

    @property
    def ok(self) -> bool:
        """No problems."""
        return not self.problems


@dataclass
class _Object:
    asset: GlassAsset
    body: int | None
    com: np.ndarray
    hull: np.ndarray


class PhysicsWorld:
    """One headless PyBullet client holding a table at z = 0 and glass objects."""

    def __init__(self, config: PhysicsConfig = PhysicsConfig(), settle: SettleConfig = SettleConfig(),
                 drop: DropConfig = DropConfig()):
        self.config, self.settle_config, self.drop_config = config, settle, drop
        self.client = p.connect(p.DIRECT)
        self._objects: list[_Object] = []
        self._state_dir = tempfile.mkdtemp(prefix="tgrasp-physics-")
        self._states: dict[int, tuple[Path, dict[int, np.ndarray]]] = {}
        self._next_state = 0
        self.table_id = -1
        self._build([], [])

    # ----------------------------------------------------------------- scene
    def _build(self, assets: list[GlassAsset], poses: list[np.ndarray]) -> None:
        self._objects = [_Object(a, None, mass_properties(a).com, mass_properties(a).hull_vertices) for a in assets]
        self._rebuild(dict(enumerate(poses)))

    def _rebuild(self, poses: dict[int, np.ndarray]) -> None:
        """A fresh simulation: the table, then object i at `poses[i]` for each key (in index
        order); objects without a pose stay removed."""
        c = self.config
        p.resetSimulation(physicsClientId=self.client)
        p.setGravity(0.0, 0.0, -c.gravity, physicsClientId=self.client)
        p.setPhysicsEngineParameter(fixedTimeStep=c.time_step, numSolverIterations=c.solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=self.client)
        self.table_id = create_table(self.client, c)
        for i, obj in enumerate(self._objects):
            obj.body = create_object_body(self.client, obj.asset, poses[i], c) if i in poses else None

    def reset(self, assets: list[GlassAsset], rng: np.random.Generator) -> SettleReport:
        """Replace the scene by `assets` dropped from random non-overlapping poses, settled.

        Draws only from `rng`. Returns the settling report; see the module docstring for what
        happens to scenes with problems. Raises ValueError if the objects do not fit the drop region.
        """
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy Generator, got {type(rng).__name__}")
        assets = list(assets)
        categories = [a.category for a in assets]
        hulls = [mass_properties(a).hull_vertices for a in assets]
        report = SettleReport(False, 0)
        for attempt in range(1, self.drop_config.max_attempts + 1):
            poses = sample_drop_poses(categories, hulls, rng, self.drop_config)
            self._build(assets, poses)
            report = self.settle()
            report.attempts = attempt
            if report.ok:
                break
        return report

    def settle(self) -> SettleReport:
        """Step until every object is at rest (or `max_steps`), then check the scene for problems."""
        s = self.settle_config
        quiet, steps = 0, 0
        while steps < s.max_steps and quiet < s.quiet_checks:
            self.step(s.check_every)
            steps += s.check_every
            quiet = quiet + 1 if self._at_rest(s.linear_speed, s.angular_speed) else 0
        settled = quiet >= s.quiet_checks
        problems = self.scene_problems()
        if not settled:
            problems.append(f"not at rest after {steps} steps")
        return SettleReport(settled, steps, 1, problems)

    def _at_rest(self, linear: float, angular: float) -> bool:
        for i in self.active_indices():
            v, w = self.object_velocity(i)
            if np.linalg.norm(v) > linear or np.linalg.norm(w) > angular:
                return False
        return True

    def scene_problems(self) -> list[str]:
        """Blow-ups, objects off the table and objects resting on others, as sentences ([] = fine)."""
        problems = [str(b) for b in self.check_blowup()]
        hx, hy = self.config.table_half_size
        for i in self.active_indices():
            T = self.object_pose(i)
            x, y = T[0, 3], T[1, 3]
            if abs(x) > hx or abs(y) > hy:
                problems.append(f"object {i} fell off the table at ({x:.3f}, {y:.3f})")
            elif lowest_point(self._objects[i].hull, T) > self.drop_config.stacked_height:
                problems.append(f"object {i} rests {lowest_point(self._objects[i].hull, T):.3f} m "
                                "above the table (stacked on another)")
        return problems

    def step(self, n: int = 1) -> None:
        """Advance the simulation by `n` steps of `config.time_step`."""
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)

    # --------------------------------------------------------------- objects
    @property
    def num_objects(self) -> int:
        """Objects given to the last `reset`, removed ones included."""
        return len(self._objects)

    def active_indices(self) -> list[int]:
        """Indices of the objects still in the world."""
        return [i for i, o in enumerate(self._objects) if o.body is not None]

    def asset(self, index: int) -> GlassAsset:
        """The asset of object `index`."""
        return self._object(index, allow_removed=True).asset

    def body_id(self, index: int) -> int:
        """PyBullet body id of object `index` (ValueError if removed)."""
        return self._object(index).body

    def object_index(self, body: int) -> int | None:
        """Object index of a PyBullet body id, None for the table or other bodies."""
        for i, o in enumerate(self._objects):
            if o.body == body:
                return i
        return None

    def _object(self, index: int, allow_removed: bool = False) -> _Object:
        if not 0 <= index < len(self._objects):
            raise ValueError(f"object index {index} out of range [0, {len(self._objects)})")
        obj = self._objects[index]
        if obj.body is None and not allow_removed:
            raise ValueError(f"object {index} has been removed")
        return obj

    def object_pose(self, index: int) -> np.ndarray:
        """(4, 4) world pose of object `index`'s canonical frame (box centre, y = axis)."""
        obj = self._object(index)
        return canonical_pose(self.client, obj.body, obj.com)

    def object_pos_quat(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and quaternion (4, x y z w) of object `index`'s canonical frame."""
        return pos_quat_from_pose(self.object_pose(index))

    def object_poses(self) -> dict[int, np.ndarray]:
        """{index: (4, 4) canonical world pose} of every object still in the world."""
        return {i: self.object_pose(i) for i in self.active_indices()}

    def object_velocity(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Linear (3,, of the centre of mass, m/s) and angular (3,, rad/s) velocity of object `index`."""
        v, w = p.getBaseVelocity(self._object(index).body, physicsClientId=self.client)
        return np.asarray(v), np.asarray(w)

    def object_lowest_point(self, index: int) -> float:
        """World z of the lowest point of object `index` (m)."""
        return lowest_point(self._object(index).hull, self.object_pose(index))

    def object_touches_table(self, index: int) -> bool:
        """Whether object `index` is in contact with the table (as of the last step)."""
        return bool(p.getContactPoints(self._object(index).body, self.table_id, physicsClientId=self.client))

    def place_object(self, index: int, T_world_object: np.ndarray) -> None:
        """Teleport object `index` so that its canonical frame is at `T_world_object`, at rest."""
        obj = self._object(index)
        set_canonical_pose(self.client, obj.body, obj.com, np.asarray(T_world_object, float))

    def remove_object(self, index: int) -> None:
        """Take object `index` out of the world (e.g. after a successful grasp)."""
        obj = self._object(index)
        p.removeBody(obj.body, physicsClientId=self.client)
        obj.body = None

    # ----------------------------------------------------------- diagnostics
    def check_blowup(self) -> list[Blowup]:
        """Signs of a blow-up: speeds beyond the configured bounds, objects below the table, NaNs."""
        c = self.config
        found = []
        for i in self.active_indices():
            v, w = self.object_velocity(i)
            z = self.object_pose(i)[2, 3]
            if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w)) and np.isfinite(z)):
                found.append(Blowup(i, "not_finite", float("nan")))
                continue
            if np.linalg.norm(v) > c.max_linear_speed:
                found.append(Blowup(i, "linear_speed", float(np.linalg.norm(v))))
            if np.linalg.norm(w) > c.max_angular_speed:
                found.append(Blowup(i, "angular_speed", float(np.linalg.norm(w))))
            if z < c.min_height:
                found.append(Blowup(i, "below_table", float(z)))
        return found

    # ---------------------------------------------------------------- states
    def save_state(self) -> int:
        """Snapshot of the whole simulation; return to it with `restore_state`.

        The world is rebuilt from the snapshot at once (see `restore_state`), so the run after
        `save_state` and every run after `restore_state` start from the same freshly built world
        and are bit-identical, whatever ran in between (other trials included).
        """
        key = self._next_state
        self._next_state += 1
        path = Path(self._state_dir) / f"state-{key}.bullet"
        p.saveBullet(str(path), physicsClientId=self.client)
        self._states[key] = (path, {i: self.object_pose(i) for i in self.active_indices()})
        self.restore_state(key)
        return key

    def restore_state(self, state: int) -> None:
        """Return to a saved snapshot bit-exactly.

        `restoreState` into the live world is not enough: contact manifolds, the broadphase's pair
        cache and constraint bookkeeping left by earlier runs (a gripper added and removed) carry
        history into the solver. So the simulation is rebuilt from scratch (table, then the
        objects still present, in index order, at their saved poses) and the snapshot's state
        (poses, velocities, contacts) is restored into that fresh world. Bodies added since the
        save (a gripper) are gone afterwards.
        """
        if state not in self._states:
            raise ValueError(f"unknown or discarded physics state {state}")
        path, poses = self._states[state]
        self._rebuild({i: poses[i] for i in self.active_indices()})
        p.restoreState(fileName=str(path), physicsClientId=self.client)

    def discard_state(self, state: int) -> None:
        """Free a saved snapshot."""
        path, _ = self._states.pop(state)
        path.unlink(missing_ok=True)

    def close(self) -> None:
        """Disconnect the client; the world is unusable afterwards. Safe to call twice."""
        if self.client >= 0:
            p.disconnect(physicsClientId=self.client)
            self.client = -1
            shutil.rmtree(self._state_dir, ignore_errors=True)

    def __enter__(self) -> "PhysicsWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
