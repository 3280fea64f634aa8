"""`keypose`: a KeyPose-style stereo keypoint estimator (no depth sensor).

Per object: stereo crops sharing rows and scale around its left/right masks (margin 1.25, cut
at the crop shards' size and area-resized to the network's, as in training), the network's
(u, v, disparity) per keypoint, triangulation (Z = fx b / D with D the full-image disparity),
and a similarity fit (Umeyama with scale) of the category's mean keypoints to the triangulated
ones: R, t directly, extents = the category's mean extents × the fitted scale. Bottles have two
keypoints, so their rotation about the axis is arbitrary (the category is symmetric about it).
Misses (object absent from a view, non-positive disparity) carry a reason in `last_failures`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from assets import CATEGORIES
from envs.render_settings import checkpoint_render_settings
from perception.api import Observation, PoseEstimate, PoseEstimator
from perception.training.checkpoint import CHECKPOINT_ROOT, CheckpointError, load_checkpoint
from perception.training.device import resolve_device
from perception.baselines.keypoints import keypoint_counts
from perception.baselines.keypose_config import KeyPoseConfig
from perception.baselines.keypose_data import stereo_input
from perception.baselines.keypose_model import KeyPoseNet
from perception.baselines.stereo_keypoints import full_disparity, triangulate_crops
from perception.similarity import umeyama
from perception.crops import crop_image, stereo_boxes
from perception.stereopose.datagen import DatagenConfig

KEYPOSE_CHECKPOINT = CHECKPOINT_ROOT / "keypose"
MAKE_KEYPOSE = ("python -m perception.datagen --split train --scenes 2000 --out data/stereopose_train --workers 2 && "
                "python -m perception.baselines.train_keypose --config cpu --data data/stereopose_train "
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
                 source_crop_size: int = DatagenConfig.crop_size):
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
        inputs, objects = [], []
        for slot, category in obs.slots():
            boxes = stereo_boxes(obs.instance_mask == slot, obs.instance_mask_right == slot, self.margin)
            if boxes is None:
                self.last_failures[slot] = "object not visible in both views"
                continue
            left, right = (crop_image(img, box, self.source_crop_size) for img, box in
                           ((obs.left_rgb, boxes[0]), (obs.right_rgb, boxes[1])))
            inputs.append(stereo_input(left, right, self.config))
            objects.append((slot, category, boxes[0].as_array(), boxes[1].as_array()))
        if not inputs:
            return []
        s = self.config.model.crop_size
        stereo = torch.from_numpy(np.stack(inputs)).to(self.device)
        category = torch.tensor([CATEGORIES.index(o[1]) for o in objects], device=self.device)
        box_l = torch.tensor(np.stack([o[2] for o in objects]), dtype=torch.float32)
        box_r = torch.tensor(np.stack([o[3] for o in objects]), dtype=torch.float32)
        with torch.no_grad():
            out = self.model(stereo, category)
        uv, disparity = out["uv"].cpu(), out["disparity"].cpu()
        n = len(objects)
        K = torch.as_tensor(obs.K, dtype=torch.float64).expand(n, 3, 3)
        baseline = torch.full((n,), float(obs.baseline), dtype=torch.float64)
        points = triangulate_crops(uv.double(), disparity.double(), box_l.double(), box_r.double(), K, baseline, s)
        estimates = []
        for k, (slot, name, bl, br) in enumerate(objects):
            c = CATEGORIES.index(name)
            count = int(self.counts[c])
            full = full_disparity(disparity[k, :count].numpy(), bl, br, s)
            if np.any(full <= 0) or not np.all(np.isfinite(full)):
                self.last_failures[slot] = f"non-positive disparity for {int((full <= 0).sum())} keypoint(s)"
                continue
            P = points[k, :count].numpy()
            R, t, scale, rms = fit_keypoints(self.canonical[c, :count], P)
            if not np.isfinite(scale) or scale <= 0:
                self.last_failures[slot] = f"keypoint fit gave a non-positive scale ({scale:.3g})"
                continue
            estimates.append(PoseEstimate(slot, name, R, t, self.mean_extents[c] * scale, score=1.0 / (1.0 + 100 * rms),
                                          extras={"keypoints_camera": P, "fit_rms_m": rms, "scale": scale}))
        return estimates


def keypose(**kwargs) -> KeyPoseEstimator:
    """The registered `keypose` estimator."""
    return KeyPoseEstimator(**kwargs)
