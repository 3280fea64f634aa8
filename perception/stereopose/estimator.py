"""The registered `stereopose` estimator: stereo crops -> StereoPoseNet -> pose solver.

    est = make_estimator("stereopose")                       # the shipped cpu checkpoint
    est = make_estimator("stereopose", mode="umeyama")       # the conventional 3D-3D fit
    est = make_estimator("stereopose", use_back=False)       # no back-view NOCS in PnP
    estimates = est.estimate(Observation.from_dict(obs))
    est.last_report["failures"]                              # {slot: reason} of skipped objects

Per occupied slot: square crops sharing rows and size around the left/right masks
(`stereo_boxes`, margin 1.25) resampled to the model's crop size exactly as the training data
were cut, M mask pixels per view drawn by a generator seeded with (seed, slot, view), one
batched forward pass for all objects of the observation, crop pixels mapped to full-image
coordinates, then `perception.stereopose.solver.solve` per object.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch

import assets
from assets.categories import CATEGORIES
from perception.api import Observation, PoseEstimate, PoseEstimator
from perception.crops import CropBox, crop_image, stereo_boxes
from perception.stereopose.checkpoint import TRAIN_FILE, CheckpointError, load_model
from perception.stereopose.config import StereoPoseConfig
from perception.training.device import resolve_device
from perception.stereopose.model import StereoPoseNet
from perception.stereopose.preprocess import (nearest_source_index, normalize_rgb, pixels_to_uv, resize_rgb_area,
                                              sample_mask_pixels)
from perception.stereopose.pose_score import pose_score
from perception.stereopose.solver import solve
from perception.stereopose.solver_geometry import extents_mode_for, mug_box
from perception.stereopose.solver_types import PoseSolution, SolveFailure, SolverConfig, StereoCorrespondences
from perception.stereopose.yaw import CANONICAL_CATEGORY, decanonicalise, decode_yaw

DEFAULT_CHECKPOINT = Path(assets.__file__).resolve().parent / "checkpoints" / "stereopose_cpu"
"""The shipped checkpoint (cpu config)."""
MAKE_CHECKPOINT = ("python -m perception.stereopose.datagen --split train --scenes N --out data/stereopose_train --workers 2 "
                   "&& python -m perception.stereopose.train --config cpu --data data/stereopose_train --out {path}")
"""How to make the checkpoint when it is missing (see README / perception.stereopose.train)."""
VIEWS = ("left", "right")


@dataclass
class ObjectCrop:
    """Network inputs of one object: normalised crops (3, S, S), sampled crop pixels (M, 2) (row, col)."""

    slot: int
    category: str
    boxes: tuple[CropBox, CropBox]
    rgb: tuple[np.ndarray, np.ndarray]
    pixels: tuple[np.ndarray, np.ndarray]


@dataclass
class NetworkPass:
    """One observation's network outputs: the posed crops, their NOCS ('{view}_{surface}' (B, M, 3),
    'reconstruction' (B, N, 3), row b = crops[b]), {slot: reason} of slots without a crop, seconds."""

    crops: list[ObjectCrop]
    nocs: dict[str, np.ndarray]
    failures: dict[int, str]
    network_s: float


def load_network(checkpoint: str | Path, device: torch.device) -> StereoPoseNet:
    """The checkpoint's network, or a CheckpointError naming the path and how to make it."""
    try:
        return load_model(checkpoint, device)
    except CheckpointError as err:
        raise CheckpointError(f"StereoPose checkpoint {checkpoint} is missing or unusable: {err}. "
                              f"Make it with: {MAKE_CHECKPOINT.format(path=checkpoint)}") from err


def source_crop_size(checkpoint: Path, default: int) -> int:
    """The crop side the training shards were stored at (train.json's data spec), else `default`."""
    try:
        return int(json.loads((checkpoint / TRAIN_FILE).read_text())["data"]["crop_size"])
    except (OSError, ValueError, KeyError, TypeError):
        return default


def prepare_object(obs: Observation, slot: int, category: str, config: StereoPoseConfig, margin: float,
                   n_points: int, seed: int, source_size: int | None = None) -> ObjectCrop | str:
    """Crops and sampled pixels of one slot, or the reason it cannot be estimated.

    Resampled as the training data were (`perception.stereopose.crop_samples`, `.data`): the box is cut
    at `source_size` (the stored crop side; default the model's) with bilinear RGB and
    nearest-pixel masks, then brought to the model's crop size by area (RGB) and nearest source
    pixel (mask). Pixels come from Generator((seed, slot, view)).
    """
    m, data = config.model, config.data
    source = source_size or m.crop_size
    index = nearest_source_index(source, m.crop_size)
    masks = (obs.instance_mask == slot, obs.instance_mask_right == slot)
    boxes = stereo_boxes(masks[0], masks[1], margin=margin)
    if boxes is None:
        return "empty mask: no " + ("left" if not masks[0].any() else "right") + " pixels"
    rgb, pixels = [], []
    for v, (view, image, mask, box) in enumerate(zip(VIEWS, (obs.left_rgb, obs.right_rgb), masks, boxes)):
        crop_mask = (crop_image(mask.astype(np.uint8), box, source, nearest=True) > 0)[np.ix_(index, index)]
        if crop_mask.sum() < data.min_mask_pixels:
            return (f"mask too small: {int(crop_mask.sum())} {view} crop pixels at {m.crop_size} px "
                    f"(need {data.min_mask_pixels})")
        crop = resize_rgb_area(crop_image(image, box, source), m.crop_size).astype(np.float32) / 255.0
        rgb.append(normalize_rgb(crop, data.rgb_mean, data.rgb_std))
        pixels.append(sample_mask_pixels(crop_mask, n_points, np.random.default_rng([seed, slot, v])))
    return ObjectCrop(slot, category, boxes, (rgb[0], rgb[1]), (pixels[0], pixels[1]))


@torch.inference_mode()
def predict_nocs(model: StereoPoseNet, crops: list[ObjectCrop], device: torch.device) -> dict[str, np.ndarray]:
    """One forward pass over all crops: '{view}_{surface}' (B, M, 3), 'reconstruction' and 'prior' (B, N, 3) and,
    with the yaw head, 'yaw_logits' (B, K)."""
    def stack(arrays) -> torch.Tensor:
        return torch.from_numpy(np.stack(arrays)).to(device)

    out = model(stack([c.rgb[0] for c in crops]), stack([c.rgb[1] for c in crops]),
                stack([pixels_to_uv(c.pixels[0]) for c in crops]), stack([pixels_to_uv(c.pixels[1]) for c in crops]),
                stack([np.int64(CATEGORIES.index(c.category)) for c in crops]))
    keys = [f"{v}_{s}" for v in VIEWS for s in model.surfaces] + ["reconstruction", "prior"]
    keys += ["yaw_logits"] if "yaw_logits" in out else []
    return {k: out[k].float().cpu().numpy() for k in keys}


def correspondences(crop: ObjectCrop, nocs: dict[str, np.ndarray], b: int, obs: Observation, crop_size: int,
                    use_back: bool) -> StereoCorrespondences:
    """Solver input of batch item b: unique sampled pixels in full-image coordinates and their NOCS."""
    views = {}
    for v, view in enumerate(VIEWS):
        _, first = np.unique(crop.pixels[v], axis=0, return_index=True)
        first = np.sort(first)
        views[view] = (crop.boxes[v].to_full(crop.pixels[v][first], crop_size), first)
    def surface(view: str, name: str):
        key = f"{view}_{name}"
        return nocs[key][b][views[view][1]] if key in nocs else None
    back = use_back and "left_back" in nocs
    return StereoCorrespondences(
        views["left"][0], views["right"][0], surface("left", "front"), surface("right", "front"), obs.K,
        obs.baseline, crop.category, surface("left", "back") if back else None,
        surface("right", "back") if back else None, shape=nocs["reconstruction"][b],
        pixel_scale=crop.boxes[0].size / crop_size, prior=nocs["prior"][b] if "prior" in nocs else None)


class StereoPoseEstimator(PoseEstimator):
    """StereoPose (paper §III) on the observation's stereo RGB and masks; no depth, no ground truth.

    checkpoint: directory of `perception.stereopose.checkpoint` (default: the shipped cpu one);
    device: 'auto' (CUDA when present), 'cpu', 'cuda', ...; mode: 'decoupled' (paper) or
    'umeyama' (3D-3D fit); use_back: back-view correspondences in PnP (the network's back maps
    still help the stereo matching); n_points: sampled pixels per view (default the config's M);
    solver: SolverConfig field overrides (dict) or a SolverConfig; max_batch: objects per forward.
    After each call, `last_report` holds {slot: reason} failures and the network/solver timings.
    """

    def __init__(self, checkpoint: str | Path | None = None, device: str = "auto", mode: str = "decoupled",
                 use_back: bool = True, n_points: int | None = None, margin: float = 1.25, seed: int = 0,
                 solver: SolverConfig | dict | None = None, max_batch: int = 16):
        self.checkpoint = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        self.device = resolve_device(device)
        self.model = load_network(self.checkpoint, self.device)
        if use_back and not self.model.config.model.back_view:
            raise ValueError(f"checkpoint {self.checkpoint} predicts no back-view NOCS; pass use_back=False")
        if isinstance(solver, SolverConfig):
            base = solver
        else:
            known = {f.name for f in fields(SolverConfig)}
            unknown = sorted(set(solver or {}) - known)
            if unknown:
                raise ValueError(f"unknown SolverConfig field(s) {unknown}; known: {sorted(known)}")
            base = SolverConfig(**(solver or {}))
        self.solver_config = replace(base, mode=mode, back_in_pnp=use_back)
        self.n_points = int(n_points or self.model.config.model.n_sample_points)
        self.source_size = source_crop_size(self.checkpoint, self.model.config.model.crop_size)
        self.margin, self.seed, self.max_batch = float(margin), int(seed), max(1, int(max_batch))
        self.name = "stereopose" + ("_umeyama" if mode == "umeyama" else "") + ("" if use_back else "_noback")
        self.last_report: dict = {}

    @property
    def last_failures(self) -> dict[int, str]:
        """{slot: reason} of the objects the last call could not pose (read by eval.benchmark)."""
        return dict(self.last_report.get("failures", {}))

    def run_network(self, obs: Observation) -> NetworkPass:
        """Crops of every occupied slot and one batched forward pass (at most max_batch per pass)."""
        start = time.perf_counter()
        failures: dict[int, str] = {}
        crops = []
        for slot, category in obs.slots():
            crop = prepare_object(obs, slot, category, self.model.config, self.margin, self.n_points, self.seed,
                                  self.source_size)
            if isinstance(crop, str):
                failures[slot] = crop
            else:
                crops.append(crop)
        nocs: dict[str, np.ndarray] = {}
        for i in range(0, len(crops), self.max_batch):
            part = predict_nocs(self.model, crops[i:i + self.max_batch], self.device)
            nocs = part if not nocs else {k: np.concatenate([nocs[k], part[k]]) for k in nocs}
        return NetworkPass(crops, nocs, failures, time.perf_counter() - start)

    def correspondences_of(self, obs: Observation, net: NetworkPass, b: int,
                           use_back: bool | None = None) -> StereoCorrespondences:
        """Solver input of crop b of `net` (back maps as the solver config's back_in_stereo unless given)."""
        back = self.solver_config.back_in_stereo if use_back is None else use_back
        return correspondences(net.crops[b], net.nocs, b, obs, self.model.config.model.crop_size, back)

    def solve_crop(self, obs: Observation, net: NetworkPass, b: int,
                   config: SolverConfig | None = None) -> PoseSolution | SolveFailure:
        """The pose of crop b: the solver (`config`, default the estimator's) on its correspondences
        and, for a view-canonical mug (model.yaw_head), the classifier's yaw turned back into the
        object frame."""
        config = config or self.solver_config
        result = solve(self.correspondences_of(obs, net, b), config)
        if not isinstance(result, PoseSolution) or "yaw_logits" not in net.nocs \
                or net.crops[b].category != CANONICAL_CATEGORY:
            return result
        yaw, confidence = decode_yaw(net.nocs["yaw_logits"][b])
        mode = extents_mode_for(CANONICAL_CATEGORY, config.extents_from)
        result = decanonicalise(result, yaw, net.nocs["reconstruction"][b], mode, config.extents_trim)
        result.extents = mug_box(result.extents, net.nocs.get("prior", [None] * (b + 1))[b], result.scale,
                                 config.mug_extents)
        result.info["yaw_confidence"] = confidence
        if config.mode == "decoupled":  # scores may weigh the classifier's confidence (pose_score)
            result.score = pose_score(result.info, config.score)
        return result

    def estimate(self, obs: Observation) -> list[PoseEstimate]:
        """Estimates for the slots the solver could pose; the others are in last_report['failures']."""
        start = time.perf_counter()
        net = self.run_network(obs)
        failures = dict(net.failures)
        share = net.network_s / max(len(net.crops), 1)
        estimates, solver_s = [], {}
        for b, crop in enumerate(net.crops):
            t0 = time.perf_counter()
            result = self.solve_crop(obs, net, b)
            solver_s[crop.slot] = time.perf_counter() - t0
            if not isinstance(result, PoseSolution):
                failures[crop.slot] = result.reason
                continue
            data = self.correspondences_of(obs, net, b, use_back=True)
            extras = {"scale": result.scale, "inlier_ratio": result.info.get("pnp_inlier_ratio", result.score),
                      "solver": result.info, "network_s": share, "solver_s": solver_s[crop.slot],
                      "latency_s": share + solver_s[crop.slot],
                      # the left view's sampled pixels and predicted NOCS, for qualitative sheets
                      "nocs_uv": data.left_uv, "nocs_front": data.left_front,
                      "nocs_back": data.left_back if data.left_back is not None else data.left_front}
            estimates.append(PoseEstimate(crop.slot, crop.category, result.R, result.t, result.extents,
                                          result.score, extras))
        self.last_report = {"failures": failures, "objects": len(obs.slots()), "network_s": net.network_s,
                            "network_s_per_object": share, "solver_s": solver_s,
                            "total_s": time.perf_counter() - start}
        return estimates


def stereopose_umeyama(**kwargs) -> StereoPoseEstimator:
    """The conventional alternative: 3D-3D similarity fit on the triangulated matches."""
    return StereoPoseEstimator(mode="umeyama", **kwargs)


def stereopose_noback(**kwargs) -> StereoPoseEstimator:
    """The decoupled solver without back-view correspondences in PnP."""
    return StereoPoseEstimator(use_back=False, **kwargs)


REFINED_SOLVER = {"axis_refine": "umeyama", "axis_refine_categories": "bottle"}
"""SolverConfig overrides of `stereopose_refined`: PnP's axis turned onto the axis of the 3D-3D fit
of the triangulated matches, for bottles (`perception.stereopose.solver_axis`). Chosen on
validation scenes of train instances (`python -m studies.stereopose.validate --grid
axis_refine=... --grid axis_refine_categories=...`): bottle 10deg5cm AP 28.6 -> 40.6 on
bottle-only scenes (results/stereopose_validation_axis_extents_single) and 33.7 -> 51.7 on
scenes drawn as the benchmark draws them (_mixed); the same turn loses on cups (85.5 -> 41.3)
and mugs (34.9 -> 9.4), and the 'stereo_y' fit loses everywhere."""


def stereopose_refined(solver: SolverConfig | dict | None = None, **kwargs) -> StereoPoseEstimator:
    """The decoupled solver with the axis refined after PnP (REFINED_SOLVER; `solver` overrides win)."""
    base = asdict_config(solver) if isinstance(solver, SolverConfig) else dict(solver or {})
    estimator = StereoPoseEstimator(solver={**REFINED_SOLVER, **base}, **kwargs)
    estimator.name = estimator.name.replace("stereopose", "stereopose_refined", 1)
    return estimator


def asdict_config(config: SolverConfig) -> dict:
    """The fields of a SolverConfig that differ from the defaults."""
    default = SolverConfig()
    return {f.name: getattr(config, f.name) for f in fields(SolverConfig)
            if getattr(config, f.name) != getattr(default, f.name)}
