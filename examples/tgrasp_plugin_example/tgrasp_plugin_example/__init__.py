"""An example plug-in estimator: an upright box of typical size at the mask's centroid and depth."""
from __future__ import annotations

import numpy as np

from perception import Observation, PoseEstimate, PoseEstimator

TYPICAL_EXTENTS = {"bottle": (0.056, 0.21, 0.056), "cup": (0.064, 0.10, 0.064), "mug": (0.097, 0.092, 0.066)}
"""Rough (dx, dy, dz) sizes in metres per category."""


class CentroidDepthEstimator(PoseEstimator):
    """Upright boxes at the mask centroid, at the median sensor depth (m) in the mask."""

    name = "centroid_depth"

    def __init__(self, min_depth_pixels: int = 10):
        self.min_depth_pixels = int(min_depth_pixels)

    def estimate(self, obs: Observation) -> list[PoseEstimate]:
        self.last_failures = {}
        K_inv = np.linalg.inv(obs.K)
        R_cw = obs.T_world_camera[:3, :3].T
        # Canonical y (up) -> world z; canonical x -> the horizontal direction facing the camera.
        up = R_cw @ np.array([0.0, 0.0, 1.0])
        estimates = []
        for slot, category in obs.slots():
            mask = obs.instance_mask == slot
            depths = obs.depth[mask]
            depths = depths[depths > 0]
            if len(depths) < self.min_depth_pixels:
                self.last_failures[slot] = f"only {len(depths)} valid depth pixels in the mask"
                continue
            v, u = np.nonzero(mask)
            ray = K_inv @ np.array([u.mean(), v.mean(), 1.0])
            extents = np.array(TYPICAL_EXTENTS[category])
            t = ray / ray[2] * (float(np.median(depths)) + extents[0] / 2)
            x = np.cross(up, t)
            x /= np.linalg.norm(x)
            R = np.stack([x, up, np.cross(x, up)], axis=1)
            estimates.append(PoseEstimate(slot, category, R, t, extents, score=float(mask.sum())))
        return estimates
