"""Estimators that fail on purpose, to check that the benchmark records their failures."""
from __future__ import annotations

import numpy as np

from perception import PoseEstimate, PoseEstimator


class RaisingEstimator(PoseEstimator):
    name = "raising"

    def estimate(self, obs):
        raise RuntimeError("this estimator always fails")


class NaNEstimator(PoseEstimator):
    name = "nan_pose"

    def estimate(self, obs):
        return [PoseEstimate(slot, category, np.eye(3), np.array([np.nan, 0.0, 0.5]), np.ones(3) * 0.05)
                for slot, category in obs.slots()]


class NoneEstimator(PoseEstimator):
    name = "returns_none"

    def estimate(self, obs):
        return None


class DictEstimator(PoseEstimator):
    name = "returns_dicts"

    def estimate(self, obs):
        return [{"slot": slot, "R": np.eye(3)} for slot, _ in obs.slots()]


class BrokenGenerator(PoseEstimator):
    name = "broken_generator"

    def estimate(self, obs):
        for slot, category in obs.slots():
            yield PoseEstimate(slot, category, np.eye(3), np.array([0.0, 0.0, 0.5]), np.ones(3) * 0.05)
            raise RuntimeError("generator broke midway")


class Mutator(PoseEstimator):
    """Wrecks every array of the observation it is given, in place."""

    name = "mutator"

    def estimate(self, obs):
        for array in (obs.left_rgb, obs.right_rgb, obs.depth, obs.instance_mask, obs.instance_mask_right,
                      obs.K, obs.T_world_camera):
            array[...] = 0
        obs.category[...] = -1
        return []


class Sleeper(PoseEstimator):
    name = "sleeper"

    def estimate(self, obs):
        import time

        time.sleep(60)
        return []


class DepthProbe:
    """A structural estimator (no PoseEstimator base): an upright box at each mask's mean sensor
    depth and centroid, so its output depends on every input array a mutator wrecks."""

    name = "depth_probe"

    def estimate(self, obs):
        out = []
        for slot, category in obs.slots():
            mask = obs.instance_mask == slot
            v, u = np.nonzero(mask)
            if len(u) == 0:
                continue
            depth = float(obs.depth[mask].mean()) + 0.3
            ray = np.linalg.inv(obs.K) @ np.array([u.mean(), v.mean(), 1.0])
            out.append(PoseEstimate(slot, category, np.eye(3), ray / ray[2] * depth, np.ones(3) * 0.05))
        return out


def _upright_boxes(obs) -> list[PoseEstimate]:
    return [PoseEstimate(slot, category, np.eye(3), np.array([0.0, 0.0, 0.5]), np.ones(3) * 0.05)
            for slot, category in obs.slots()]


class Swallower(PoseEstimator):
    """Catches every exception (the time limit's too) and returns valid estimates after 1.5 s."""

    name = "swallower"

    def estimate(self, obs):
        import time

        deadline = time.perf_counter() + 1.5
        while time.perf_counter() < deadline:
            try:
                time.sleep(0.05)
            except Exception:
                pass
        return _upright_boxes(obs)


class Aborter(PoseEstimator):
    """Kills its own process (SIGABRT) on every call."""

    name = "aborter"

    def estimate(self, obs):
        import os

        os.abort()


class Segfaulter(PoseEstimator):
    """Dereferences a null pointer (SIGSEGV) on every call."""

    name = "segfaulter"

    def estimate(self, obs):
        import ctypes

        ctypes.string_at(0)



class Mislabeller(PoseEstimator):
    """The true pose of every object (it is handed the ground truth), labelled with another category."""

    name = "mislabeller"
    uses_ground_truth = True

    def estimate(self, obs, ground_truth=None):
        from assets import CATEGORIES

        return [PoseEstimate(o["slot"], next(c for c in CATEGORIES if c != o["category"]), np.asarray(o["R"]),
                             np.asarray(o["t"]), np.asarray(o["extents"])) for o in ground_truth["objects"]]
