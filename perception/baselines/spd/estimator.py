"""SPD-style RGB-D category-level estimators on one trained network, differing only in the depth:

- `spd_completed`: DFNet-completed sensor depth (the paper's "TransCG + SPD");
- `spd_raw`: the raw active-stereo depth;
- `spd_gtdepth`: the exact depth of the first surface — an upper bound that uses privileged
  input (`uses_ground_truth = True`): it must be called as `estimate(obs, ground_truth=info)`
  with `info` from an env made with `ground_truth_maps=True` (it reads `info["maps"]["depth_gt"]`).

Per object: a square crop around the left mask (margin 1.25), the mask pixels with a depth
reading back-projected to points (n sampled), the network's NOCS for them, RANSAC + Umeyama to a
similarity transform, extents from the reconstruction P + D times the scale. Too few depth
points, or RANSAC giving up, is a miss whose reason is in `last_failures[slot]`.
`estimate` is `network_pass` (every object in one batch: a `PointsPass` with the sampled pixels,
points and NOCS) then `fit` per object; the diagnosis (`studies.baselines.diagnose_points`) calls
the same two steps.

The SGPA variants (`sgpa_estimator`) are these classes with another network: a subclass sets
`family`, `config_class`, `network` and `make_command`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch

from assets import CATEGORIES
from envs.render_settings import checkpoint_render_settings
from perception.api import Observation, PoseEstimate, PoseEstimator
from perception.training.checkpoint import CHECKPOINT_ROOT, load_checkpoint
from perception.training.device import resolve_device
from perception.baselines.dfnet.completion import DFNET_CHECKPOINT, DepthCompleter
from perception.baselines.shard_stream import collate
from perception.baselines.spd.config import SPDConfig
from perception.baselines.spd.data import spd_input
from perception.baselines.spd.model import SPDNet
from perception.similarity import SimilarityError, extents_from_reconstruction, nocs_pose, ransac_similarity
from perception.crops import CropBox, crop_image, stereo_boxes

SPD_CHECKPOINT = CHECKPOINT_ROOT / "spd"
MAKE_SPD = ("python -m perception.stereopose.datagen --split train --scenes 2000 --out data/stereopose_train --workers 2 && "
            "python -m perception.baselines.spd.train --config cpu --data data/stereopose_train "
            "--out assets/checkpoints/spd")
DEPTH_SOURCES = ("completed", "raw", "gt")


@dataclass
class PointsPass:
    """One network pass over an observation's objects (B of them, batch order = slot order)."""

    objects: list[tuple[int, str]]
    """(slot, category) of each batch row."""
    inputs: list[dict[str, np.ndarray]]
    """`spd_input` of each row: 'points_camera' (n, 3), 'pixels' (n, 2) crop (row, col), ..."""
    boxes: list[CropBox]
    """The left crop box of each row."""
    nocs: np.ndarray
    """(B, n, 3) predicted NOCS of the points."""
    reconstruction: np.ndarray
    """(B, N, 3) P + D."""
    rng: np.random.Generator
    """The estimator's generator after the point sampling; the fits draw from it, in row order."""


def ground_truth_depth(ground_truth: Any, shape: tuple[int, int]) -> np.ndarray:
    """The exact depth map from the env's `info` (info["maps"]["depth_gt"]) or a {"depth_gt": ...} map."""
    depth = None
    if isinstance(ground_truth, Mapping):
        maps = ground_truth.get("maps")
        if isinstance(maps, Mapping) and "depth_gt" in maps:
            depth = maps["depth_gt"]
        elif "depth_gt" in ground_truth:
            depth = ground_truth["depth_gt"]
    if depth is None:
        raise ValueError("the *_gtdepth estimators need the env's ground-truth depth: call "
                         "estimate(obs, ground_truth=info) with info from an env made with ground_truth_maps=True")
    depth = np.asarray(depth, np.float32)
    if depth.shape != shape:
        raise ValueError(f"ground-truth depth is {depth.shape}, the observation {shape}")
    return depth


class SPDEstimator(PoseEstimator):
    """SPD-style estimator on completed or raw sensor depth; see the module docstring."""

    family = "spd"
    """Prefix of the registered names: {family}_completed, {family}_raw, {family}_gtdepth."""
    config_class: type[SPDConfig] = SPDConfig
    """The checkpoint's config.json class."""
    network = staticmethod(lambda config: SPDNet(config.model))
    """config -> the (untrained) network the checkpoint's weights load into."""
    make_command = MAKE_SPD
    """The command that makes the default checkpoint (named by a CheckpointError)."""

    def __init__(self, depth_source: str = "raw", checkpoint: str | Path = SPD_CHECKPOINT,
                 dfnet_checkpoint: str | Path = DFNET_CHECKPOINT, device: str = "auto", seed: int = 0,
                 margin: float = 1.25):
        if depth_source not in DEPTH_SOURCES:
            raise ValueError(f"depth_source must be one of {DEPTH_SOURCES}, got {depth_source!r}")
        if (depth_source == "gt") != self.uses_ground_truth:
            raise ValueError(f"use {self.family}_gtdepth for ground-truth depth")
        self.depth_source, self.margin, self.seed = depth_source, float(margin), int(seed)
        self.name = f"{self.family}_{'gtdepth' if depth_source == 'gt' else depth_source}"
        self.device = resolve_device(device)
        self.model, self.config = load_checkpoint(checkpoint, self.config_class, self.network, self.make_command,
                                                  self.device)
        self.completer = DepthCompleter(dfnet_checkpoint, device) if depth_source == "completed" else None
        networks = (checkpoint, dfnet_checkpoint) if self.completer else (checkpoint,)
        self.trained_render_settings = checkpoint_render_settings(*networks)
        self.last_failures: dict[int, str] = {}

    def depth_map(self, obs: Observation, ground_truth: Any = None) -> np.ndarray:
        """(H, W) depth (m, 0 = none) this variant works on."""
        if self.depth_source == "raw":
            return obs.depth
        if self.depth_source == "completed":
            return self.completer.complete(obs.left_rgb, obs.depth)
        return ground_truth_depth(ground_truth, obs.depth.shape)

    def network_pass(self, obs: Observation, ground_truth: Any = None) -> PointsPass:
        """The network on every object of `obs` (crops, depth points, NOCS); misses go to `last_failures`."""
        self.last_failures = {}
        depth = self.depth_map(obs, ground_truth)
        rng = np.random.default_rng(self.seed)
        s = self.config.model.crop_size
        inputs, objects, boxes = [], [], []
        for slot, category in obs.slots():
            mask = obs.instance_mask == slot
            pair = stereo_boxes(mask, mask, self.margin)
            if pair is None:
                self.last_failures[slot] = "empty mask"
                continue
            box = pair[0]
            sample = spd_input(crop_image(obs.left_rgb, box, s), crop_image(mask.astype(np.uint8), box, s, True) > 0,
                               crop_image(depth.astype(np.float32), box, s, True), box.as_array(), obs.K,
                               self.config, rng)
            if sample is None:
                self.last_failures[slot] = (f"too few valid depth points in the mask (< {self.config.data.min_points}, "
                                            f"{self.depth_source} depth)")
                continue
            sample["category"] = np.int64(CATEGORIES.index(category))
            inputs.append(sample)
            objects.append((slot, category))
            boxes.append(box)
        if not inputs:
            return PointsPass([], [], [], np.zeros((0, self.config.model.n_points, 3)), np.zeros((0, 0, 3)), rng)
        batch = {k: v.to(self.device) for k, v in collate(inputs).items()}
        with torch.no_grad():
            out = self.model.forward_batch(batch)
        return PointsPass(objects, inputs, boxes, out["nocs"].cpu().numpy(), out["reconstruction"].cpu().numpy(), rng)

    def fit(self, net: PointsPass, k: int) -> PoseEstimate | None:
        """RANSAC + Umeyama pose of object k of a pass (None, reason in `last_failures`, if it fails)."""
        slot, category = net.objects[k]
        try:
            fit = ransac_similarity(net.nocs[k], net.inputs[k]["points_camera"], net.rng)
        except SimilarityError as err:
            self.last_failures[slot] = str(err)
            return None
        R, t, scale = nocs_pose(fit)
        return PoseEstimate(slot, category, R, t, extents_from_reconstruction(net.reconstruction[k], scale),
                            score=fit.inlier_ratio,
                            extras={"depth_source": self.depth_source, "inlier_ratio": fit.inlier_ratio,
                                    "valid_depth_pixels": int(net.inputs[k]["valid_pixels"]), "scale": scale})

    def estimate(self, obs: Observation, ground_truth: Any = None) -> list[PoseEstimate]:
        net = self.network_pass(obs, ground_truth)
        return [e for k in range(len(net.objects)) if (e := self.fit(net, k)) is not None]


class GroundTruthDepthSPD(SPDEstimator):
    """`spd_gtdepth`: the SPD network on the exact depth — labelled privileged (uses_ground_truth).

    Call as `estimate(obs, ground_truth=info)`, `info` from an env with `ground_truth_maps=True`.
    """

    uses_ground_truth = True

    def __init__(self, **kwargs):
        super().__init__(depth_source="gt", **kwargs)


def spd_completed(**kwargs) -> SPDEstimator:
    """TransCG + SPD: the SPD network on DFNet-completed depth."""
    return SPDEstimator(depth_source="completed", **kwargs)


def spd_raw(**kwargs) -> SPDEstimator:
    """The SPD network on the raw active-stereo depth."""
    return SPDEstimator(depth_source="raw", **kwargs)


def spd_gtdepth(**kwargs) -> GroundTruthDepthSPD:
    """The SPD network on ground-truth depth (privileged upper bound)."""
    return GroundTruthDepthSPD(**kwargs)
