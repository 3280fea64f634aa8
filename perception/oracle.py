"""The oracle: ground-truth poses, optionally perturbed by noise of a set size."""
from __future__ import annotations

import numpy as np

from perception.api import Observation, PoseEstimate, PoseEstimator
from physics.transforms import rotation_about

NOISE_SHORTFALL = 1e-7
"""Relative amount by which the drawn noise stays under its named size: `oracle_5mm_5deg` is off by
5·(1 − 1e-7) mm and degrees, strictly inside a 5 mm / 5° threshold by far more than rounding
error (~1e-14°) or the scorer's 1e-9 comparison tolerance, and equal to the name to 7 digits."""


class OracleEstimator(PoseEstimator):
    """Returns the true pose of every object; the only estimator fed ground truth.

    With noise, each estimate is rotated by `rotation_noise_deg` about a random axis and shifted by
    `translation_noise_m` in a random direction, both scaled by 1 − `NOISE_SHORTFALL` so that the
    error lies strictly inside thresholds of the named size (drawn from `seed` and the object's
    true position, so the same object gets the same noise on every call). The geodesic error
    equals the rotation size; the symmetric (y-axis) error is at most that.
    """

    uses_ground_truth = True

    def __init__(self, rotation_noise_deg: float = 0.0, translation_noise_m: float = 0.0, seed: int = 0):
        if rotation_noise_deg < 0 or translation_noise_m < 0:
            raise ValueError("noise sizes must be >= 0")
        self.rotation_noise_deg = float(rotation_noise_deg)
        self.translation_noise_m = float(translation_noise_m)
        self.seed = int(seed)
        noisy = self.rotation_noise_deg > 0 or self.translation_noise_m > 0
        self.name = (f"oracle_{self.translation_noise_m * 1000:g}mm_{self.rotation_noise_deg:g}deg"
                     if noisy else "oracle")

    def estimate(self, obs: Observation, ground_truth: dict | list[dict] | None = None) -> list[PoseEstimate]:
        """Estimates from `ground_truth`: the env's `info` (or its `info["objects"]` list), one per object."""
        if ground_truth is None:
            raise ValueError("the oracle needs the env's ground truth (its info dict)")
        objects = ground_truth["objects"] if isinstance(ground_truth, dict) else ground_truth
        estimates = []
        for gt in objects:
            R, t = np.asarray(gt["R"], float), np.asarray(gt["t"], float)
            rng = self._noise_rng(t)
            if self.rotation_noise_deg > 0:
                axis = rng.normal(size=3)
                R = rotation_about(axis, np.deg2rad(self.rotation_noise_deg * (1 - NOISE_SHORTFALL))) @ R
            if self.translation_noise_m > 0:
                step = rng.normal(size=3)
                t = t + self.translation_noise_m * (1 - NOISE_SHORTFALL) * step / np.linalg.norm(step)
            estimates.append(PoseEstimate(int(gt["slot"]), gt["category"], R, t, np.asarray(gt["extents"], float)))
        return estimates

    def _noise_rng(self, t: np.ndarray) -> np.random.Generator:
        """A generator seeded by `seed` and the object's true position: the same object gets the same
        noise whatever the call order, so records do not depend on how scenes are spread over workers."""
        return np.random.default_rng([self.seed, *np.frombuffer(np.asarray(t, np.float64).tobytes(), np.uint32)])
