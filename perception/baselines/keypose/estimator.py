"""`keypose`: a KeyPose-style stereo keypoint estimator (no depth sensor).

Per object: stereo crops sharing rows and scale around its left/right masks (margin 1.25, cut
at the crop shards' size and area-resized to the network's, as in training), the network's
(u, v, disparity) per keypoint, triangulation (Z = fx b / D with D the full-image disparity),
and a similarity fit (Umeyama with scale) of the category's mean keypoints to the triangulated
ones: R, t directly, extents = the category's mean extents × the fitted scale. Bottles have two
keypoints, so their rotation about the axis is arbitrary (the category is symmetric about it).
The estimate's score is the `score` chosen among `keypose_score.KEYPOSE_SCORES` (the fit residual,
or the keypoint uncertainty the heatmaps imply) on validation scenes of train instances.
Misses (object absent from a view, non-positive disparity) carry a reason in `last_failures`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from assets import CATEGORIES
from envs.render_settings import checkpoint_render_settings
from perception.api import Observation, PoseEstimate, PoseEstimator
from perception.training.checkpoint import CHECKPOINT_ROOT, CheckpointError, load_checkpoint
from perception.training.device import resolve_device
from perception.baselines.keypose.keypoints import keypoint_counts
from perception.baselines.keypose.config import KeyPoseConfig
from perception.baselines.keypose.data import stereo_input
from perception.baselines.keypose.model import KeyPoseNet
from perception.baselines.keypose.score import KEYPOSE_SCORES, keypose_score, keypose_signals
from perception.baselines.keypose.stereo_keypoints import full_disparity, triangulate_crops
from perception.similarity import umeyama
from perception.crops import crop_image, stereo_boxes
from perception.stereopose.crop_samples import DatagenConfig

KEYPOSE_CHECKPOINT = CHECKPOINT_ROOT / "keypose"
DEFAULT_SCORE = "keypoint_sigma_fit"
"""The pose score (`keypose_score`), chosen by `python -m studies.baselines.validate_keypose --objects 60`
(results/keypose_validation: mean 10deg5cm recall - AP gap 9.8, against 11.8 for the fit residual)."""
MAKE_KEYPOSE = ("python -m perception.stereopose.datagen --split train --scenes 2000 --out data/stereopose_train --workers 2 && "
                "python -m perception.baselines.keypose.train --config cpu --data data/stereopose_train "
                "--out assets/checkpoints/keypose")


def fit_keypoints(canonical: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(R, t, scale, rms residual (m)) with points ≈ scale R canonical + t, both (k, 3), k >= 2."""
    s, R, t = umeyama(canonical, points, with_scale=True)
    residual = points - (s * canonical @ R.T + t)
    return R, t, s, float(np.sqrt((residual ** 2).sum(1).mean()))


class KeyPoseEstimator(PoseEstimator):
    """See the module docstring."""

    name = "keypose"

    def __init__(self, checkpoint: str | Path = KEYPOSE_CHECKPOINT, device: str = "auto", margin: float = 1.25,
                 source_crop_size: int = DatagenConfig.crop_size, score: str = DEFAULT_SCORE):
        if score not in KEYPOSE_SCORES:
            raise ValueError(f"unknown KeyPose score {score!r}; one of {KEYPOSE_SCORES}")
        self.score = score
        self.device = resolve_device(device)
        self.model, self.config = load_checkpoint(checkpoint, KeyPoseConfig, lambda c: KeyPoseNet(c.model),
                                                  MAKE_KEYPOSE, self.device)
        if not torch.all(self.model.mean_extents > 0):
            raise CheckpointError(f"{checkpoint}: model.pt holds no category keypoint table (mean extents are 0); "
                                  f"make it with `{MAKE_KEYPOSE}`")
        self.canonical = self.model.canonical.cpu().numpy().astype(np.float64)
        self.mean_extents = self.model.mean_extents.cpu().numpy().astype(np.float64)
        self.counts = keypoint_counts()
        self.margin, self.source_crop_size = float(margin), int(source_crop_size)
        self.trained_render_settings = checkpoint_render_settings(checkpoint)
        self.last_failures: dict[int, str] = {}

    def estimate(self, obs: Observation) -> list[PoseEstimate]:
        self.last_failures = {}
        net = self.network_pass(obs)
        estimates = []
        for k, (slot, category, box_l, box_r) in enumerate(net.objects):
            estimate = self.fit(category, slot, box_l, box_r, net.uv[k], net.disparity[k], obs.K, obs.baseline,
                                net.spread[k], net.disparity_spread[k])
            if estimate is not None:
                estimates.append(estimate)
        return estimates

    def network_pass(self, obs: Observation) -> "KeyPoseNetworkPass":
        """The network's keypoints of every object visible in both views (failures go to
        `last_failures`); `estimate` is this followed by `fit` per object."""
        objects, inputs = [], []
        for slot, category in obs.slots():
            boxes = stereo_boxes(obs.instance_mask == slot, obs.instance_mask_right == slot, self.margin)
            if boxes is None:
                self.last_failures[slot] = "object not visible in both views"
                continue
            left, right = (crop_image(img, box, self.source_crop_size) for img, box in
                           ((obs.left_rgb, boxes[0]), (obs.right_rgb, boxes[1])))
            inputs.append(stereo_input(left, right, self.config))
            objects.append((slot, category, boxes[0].as_array(), boxes[1].as_array()))
        k = self.canonical.shape[1]
        if not inputs:
            return KeyPoseNetworkPass([], np.zeros((0, k, 2)), np.zeros((0, k)), np.zeros((0, k)), np.zeros((0, k)))
        stereo = torch.from_numpy(np.stack(inputs)).to(self.device)
        category = torch.tensor([CATEGORIES.index(o[1]) for o in objects], device=self.device)
        with torch.no_grad():
            out = self.model(stereo, category)
        return KeyPoseNetworkPass(objects, *(out[key].cpu().double().numpy()
                                             for key in ("uv", "disparity", "spread", "disparity_spread")))

    def fit(self, category: str, slot: int, box_l: np.ndarray, box_r: np.ndarray, uv: np.ndarray,
            disparity: np.ndarray, K: np.ndarray, baseline: float, spread: np.ndarray | None = None,
            disparity_spread: np.ndarray | None = None) -> PoseEstimate | None:
        """The pose from one object's crop keypoints: uv (K_max, 2) left-crop px and disparity
        (K_max,) crop px, with their heatmap variances (K_max,) crop px^2 (None: 0); rows past the
        category's count are ignored. None with the reason in `last_failures` when the keypoints
        give none. The score is `self.score` of the fit's signals (extras['signals'])."""
        c = CATEGORIES.index(category)
        count, s = int(self.counts[c]), self.config.model.crop_size
        full = full_disparity(disparity[:count], box_l, box_r, s)
        if np.any(full <= 0) or not np.all(np.isfinite(full)):
            self.last_failures[slot] = f"non-positive disparity for {int((full <= 0).sum())} keypoint(s)"
            return None
        P = triangulate_crops(*(torch.as_tensor(np.asarray(a, np.float64))[None] for a in
                                (uv[:count], disparity[:count], box_l, box_r, K)),
                              torch.tensor([float(baseline)], dtype=torch.float64), s)[0].numpy()
        R, t, scale, rms = fit_keypoints(self.canonical[c, :count], P)
        if not np.isfinite(scale) or scale <= 0:
            self.last_failures[slot] = f"keypoint fit gave a non-positive scale ({scale:.3g})"
            return None
        crop_to_full = float(box_l[2]) / s
        zeros = np.zeros(count)
        signals = keypose_signals(P, rms, (zeros if spread is None else spread[:count]) * crop_to_full ** 2,
                                  (zeros if disparity_spread is None else disparity_spread[:count]) * crop_to_full ** 2,
                                  full, float(np.asarray(K)[0, 0]))
        return PoseEstimate(slot, category, R, t, self.mean_extents[c] * scale, score=keypose_score(signals, self.score),
                            extras={"keypoints_camera": P, "fit_rms_m": rms, "scale": scale, "signals": signals})


@dataclass
class KeyPoseNetworkPass:
    """The network's output for the n objects of one observation."""

    objects: list[tuple[int, str, np.ndarray, np.ndarray]]
    """(slot, category, left box (u0, v0, size), right box) per object."""
    uv: np.ndarray
    """(n, K_max, 2) float64 keypoints in left-crop pixels."""
    disparity: np.ndarray
    """(n, K_max) float64 crop disparities."""
    spread: np.ndarray
    """(n, K_max) heatmap variance of (u, v) (crop px^2)."""
    disparity_spread: np.ndarray
    """(n, K_max) variance of the disparity map under the heatmap (crop px^2)."""


def keypose(**kwargs) -> KeyPoseEstimator:
    """The registered `keypose` estimator."""
    return KeyPoseEstimator(**kwargs)
