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
