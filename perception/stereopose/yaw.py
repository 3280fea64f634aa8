"""View-canonical mugs: NOCS targets turned to the canonical yaw, and the yaw classifier that turns
the pose back (docs/decisions.md).

A mug's NOCS are ambiguous in yaw wherever its handle cannot be told toward from away: trained on
its own frame, the network hedges the body's x-z coordinates toward the axis and PnP places the
shrunken model too near. With `model.yaw_head` the mug is treated as bottles and cups are: its
targets are expressed in the frame turned about y so +z faces the left camera (`canonical_yaw`),
which makes the body's NOCS a function of the view alone, and a classifier over `yaw_bins` bins
predicts the yaw psi of that turn; the pose is R = R_canonical rot_y(psi)^T.

    logits = net(...)["yaw_logits"]                     # (B, K)
    loss = yaw_loss(logits, yaw, valid, sigma_bins=1.0)  # (B,), 0 where not valid
    psi, confidence = decode_yaw(logits[0].numpy())      # radians, probability mass near the peak
"""
from __future__ import annotations

import math

import numpy as np
import torch

from perception.stereopose.crop_samples import canonical_yaw, rotate_nocs
from perception.stereopose.solver_geometry import shape_extents
from perception.stereopose.solver_types import PoseSolution
from physics.transforms import rot_y

CANONICAL_CATEGORY = "mug"
"""The asymmetric category the yaw head canonicalises (bottles and cups are canonical in the data)."""
DECODE_WIDTH_BINS = 1.5
"""Width (in bins) of the kernel that smooths the yaw probabilities before their mode is taken."""


def bin_centres(bins: int) -> np.ndarray:
    """(K,) centres of K equal yaw bins over [-pi, pi): -pi + (k + 0.5) 2 pi / K."""
    return -math.pi + (np.arange(bins) + 0.5) * (2 * math.pi / bins)


def soft_targets(yaw: torch.Tensor, bins: int, sigma_bins: float) -> torch.Tensor:
    """(B,) yaw (radians) -> (B, K) von Mises targets exp(kappa cos(c_k - yaw)), normalised,
    with kappa = 1 / sigma^2 for sigma = sigma_bins bin widths."""
    if sigma_bins <= 0:
        raise ValueError(f"sigma_bins must be > 0, got {sigma_bins}")
    centres = torch.as_tensor(bin_centres(bins), dtype=yaw.dtype, device=yaw.device)
    kappa = 1.0 / (sigma_bins * 2 * math.pi / bins) ** 2
    return (kappa * torch.cos(centres[None, :] - yaw[:, None])).softmax(dim=-1)


def yaw_loss(logits: torch.Tensor, yaw: torch.Tensor, valid: torch.Tensor, sigma_bins: float) -> torch.Tensor:
    """Cross-entropy (B,) of (B, K) logits against the soft targets of `yaw` (B,); 0 where `valid` is False."""
    if logits.ndim != 2 or yaw.shape != logits.shape[:1] or valid.shape != yaw.shape:
        raise ValueError(f"yaw loss needs logits (B, K), yaw (B,), valid (B,); got {tuple(logits.shape)}, "
                         f"{tuple(yaw.shape)}, {tuple(valid.shape)}")
    targets = soft_targets(yaw.to(logits.dtype), logits.shape[1], sigma_bins)
    ce = -(targets * logits.log_softmax(dim=-1)).sum(dim=-1)
    return torch.where(valid.bool(), ce, torch.zeros_like(ce))


def decode_yaw(logits: np.ndarray, iterations: int = 20) -> tuple[float, float]:
    """(K,) logits -> (yaw in (-pi, pi], confidence): the mode of the bin probabilities smoothed by a
    von Mises kernel of DECODE_WIDTH_BINS bins, found by mean shift from the arg-max bin (a
    symmetric peak decodes to its centre, between bins too), and the probability mass within
    that kernel width of it."""
    logits = np.asarray(logits, np.float64)
    p = np.exp(logits - logits.max())
    p /= p.sum()
    centres = bin_centres(len(p))
    width = DECODE_WIDTH_BINS * 2 * math.pi / len(p)
    kappa = 1.0 / width ** 2
    yaw = float(centres[int(np.argmax(p))])
    for _ in range(iterations):
        w = p * np.exp(kappa * (np.cos(centres - yaw) - 1.0))
        yaw = math.atan2(float(w @ np.sin(centres)), float(w @ np.cos(centres)))
    near = np.abs((centres - yaw + math.pi) % (2 * math.pi) - math.pi) <= width
    return yaw, float(p[near].sum())


def canonicalise_sample(sample: dict[str, np.ndarray], nocs_keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """A mug sample turned to the canonical yaw (in place): the NOCS targets under `nocs_keys`
    ((M, 3), zeros kept where no surface), 'model_points' and 'R'; adds 'yaw' (the turn, float32)."""
    R, t = np.asarray(sample["R"], np.float64), np.asarray(sample["t"], np.float64)
    yaw = canonical_yaw(R, t)
    R_y = rot_y(yaw)
    for key in nocs_keys:
        q = np.asarray(sample[key], np.float64)
        sample[key] = rotate_nocs(q, R_y, q.any(axis=-1)).astype(np.float32)
    sample["model_points"] = ((np.asarray(sample["model_points"], np.float64) - 0.5) @ R_y + 0.5).astype(np.float32)
    sample["R"] = (R @ R_y).astype(np.float32)
    sample["yaw"] = np.float32(yaw)
    return sample


def decanonicalise(solution: PoseSolution, yaw: float, shape: np.ndarray | None, extents_from: str,
                   trim: float = 0.02) -> PoseSolution:
    """The object-frame pose of a solution found in the canonical frame: R rot_y(yaw)^T, and the
    extents (`shape_extents` mode `extents_from`, `trim`) of the (canonical) reconstructed `shape`
    (N, 3) turned back (kept when shape is None)."""
    R_y = rot_y(yaw)
    extents = solution.extents
    if shape is not None:
        extents = shape_extents((np.asarray(shape, np.float64) - 0.5) @ R_y.T + 0.5, solution.scale, extents_from, trim)
    info = dict(solution.info, yaw_deg=math.degrees(yaw))
    return PoseSolution(solution.R @ R_y.T, solution.t, solution.scale, extents, solution.score, info)
