"""StereoPose losses (paper §III-D): epipolar, chamfer, NOCS L1, assignment entropy, deformation.

Every term is a pure function returning one value per sample (B,); `StereoPoseLoss` weights
them (0.01 / 5.0 / 1.0 / 1e-4 / 0.01 by default) into the total.

Symmetric categories need nothing here: the data generator canonicalises the yaw of bottles and
cups (rotation about the canonical y axis), so their NOCS targets are consistent between views
and samples, and plain L1 against the stored maps is the right loss (docs/design.md §symmetry). With
`model.yaw_head` the loader canonicalises mugs too, and a yaw cross-entropy (weight `w_yaw`,
mug samples only) trains the classifier that undoes it (perception.stereopose.yaw).
"""
from __future__ import annotations

import torch
from torch import nn

from perception.stereopose.config import LossConfig
from perception.stereopose.geometry import (crop_to_image, epipolar_distance, fundamental_matrix,
                                            rectified_extrinsics)
from perception.stereopose.yaw import yaw_loss


def squared_distances(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B, P, D) x (B, Q, D) -> (B, P, Q) squared Euclidean distances (|a|^2 + |b|^2 - 2 a.b, >= 0)."""
    if a.ndim != 3 or b.ndim != 3 or a.shape[0] != b.shape[0] or a.shape[2] != b.shape[2]:
        raise ValueError(f"point sets must be (B, P, D) and (B, Q, D), got {tuple(a.shape)}, {tuple(b.shape)}")
    d = a.pow(2).sum(-1, keepdim=True) + b.pow(2).sum(-1).unsqueeze(1) - 2.0 * (a @ b.transpose(1, 2))
    return d.clamp_min(0.0)


def chamfer_squared(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Chamfer distance on squared distances between (B, N, 3) and (B, P, 3) -> (B,).

    mean_x min_y |x - y|^2 + mean_y min_x |x - y|^2 (means, as SPD's code, not the paper's sums).
    """
    d = squared_distances(a, b)
    return d.min(dim=2).values.mean(dim=1) + d.min(dim=1).values.mean(dim=1)


def nocs_l1(pred: torch.Tensor, target: torch.Tensor, beta: float = 0.0) -> torch.Tensor:
    """Per-point L1 (summed over xyz, averaged over points) of (B, M, 3) maps -> (B,).

    beta > 0 switches to smooth L1 with threshold beta (quadratic below it, SPD's variant).
    """
    if pred.shape != target.shape:
        raise ValueError(f"prediction {tuple(pred.shape)} and target {tuple(target.shape)} differ")
    diff = (pred - target).abs()
    if beta > 0:
        diff = torch.where(diff < beta, 0.5 * diff.pow(2) / beta, diff - 0.5 * beta)
    return diff.sum(dim=-1).mean(dim=-1)


def assignment_entropy(logits: torch.Tensor) -> torch.Tensor:
    """(1/M) sum_i sum_j -a_ij log a_ij of a = softmax(logits) over N, logits (B, M, N) -> (B,).

    Computed as logsumexp(z) - sum_j a_j z_j (exact, no log of zero).
    """
    a = logits.softmax(dim=-1)
    return (torch.logsumexp(logits, dim=-1) - (a * logits).sum(dim=-1)).mean(dim=-1)


def deformation_size(deformation: torch.Tensor) -> torch.Tensor:
    """Mean norm of the (B, N, 3) deformation -> (B,)."""
    return deformation.norm(dim=-1).mean(dim=-1)


def soft_correspondence(nocs_from: torch.Tensor, nocs_to: torch.Tensor, pixels_to: torch.Tensor,
                        temperature: float) -> torch.Tensor:
    """Expected matching pixel (B, P, 2) in the other view for each of P points.

    Weights softmax_j(-|m_i - m'_j|^2 / temperature) over the other view's (B, Q, 3) NOCS, applied to
    its (B, Q, 2) pixels: differentiable in both NOCS maps.
    """
    weights = (squared_distances(nocs_from, nocs_to) * (-1.0 / temperature)).softmax(dim=-1)
    return weights @ pixels_to


def epipolar_loss(nocs_left: torch.Tensor, nocs_right: torch.Tensor, pix_left: torch.Tensor,
                  pix_right: torch.Tensor, F: torch.Tensor, temperature: float) -> torch.Tensor:
    """Mean |epipolar residual| in pixels (B,) of soft NOCS correspondences left -> right.

    pix_* are full-image pixel coordinates (B, M, 2); F (B, 3, 3) with p_r^T F p_l = 0.
    """
    expected_right = soft_correspondence(nocs_left, nocs_right, pix_right, temperature)
    return epipolar_distance(pix_left, expected_right, F).abs().mean(dim=-1)


def batch_fundamental(batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """(B, 3, 3) F of the batch's rectified rig (identical K, right = left + baseline along x)."""
    K = batch["K"].double()
    R, t = rectified_extrinsics(batch["baseline"].double())
    return fundamental_matrix(K, K, R, t).float()


class StereoPoseLoss(nn.Module):
    """Weighted sum of the paper's terms; forward(outputs, batch) -> dict of scalars with 'total'.

    NOCS L1: mean over the two views of (front [+ back]) per-view L1, so switching the back view
    off (ablation A) removes exactly the back terms. With `config.epipolar` off (ablation C) the
    epipolar residual is still reported, without gradient, but not added to the total.
    `epipolar_scale` (0..1, default 1) multiplies the epipolar weight: the trainer's warm-up.
    """

    def __init__(self, config: LossConfig, crop_size: int, back_view: bool = True):
        super().__init__()
        self.config, self.crop_size = config, crop_size
        self.surfaces = ("front", "back") if back_view else ("front",)
        self.epipolar_scale = 1.0

    def forward(self, out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        c = self.config
        terms: dict[str, torch.Tensor] = {}
        terms["chamfer"] = chamfer_squared(out["reconstruction"], batch["model_points"]).mean()
        nocs, entropy = 0.0, 0.0
        for view in ("left", "right"):
            for surface in self.surfaces:
                key = f"{view}_{surface}"
                term = nocs_l1(out[key], batch[key], c.nocs_smooth_l1_beta).mean()
                terms[f"nocs_{key}"] = term.detach()
                nocs = nocs + 0.5 * term
                entropy = entropy + assignment_entropy(out[f"logits_{key}"]).mean() / (2 * len(self.surfaces))
        terms["nocs"], terms["entropy"] = nocs, entropy
        terms["deform"] = deformation_size(out["deformation"]).mean()
        active = c.epipolar and self.epipolar_scale > 0
        with torch.set_grad_enabled(active and torch.is_grad_enabled()):
            terms["epipolar"] = self.epipolar(out, batch)
        total = (c.w_chamfer * terms["chamfer"] + c.w_nocs * terms["nocs"] + c.w_entropy * terms["entropy"]
                 + c.w_deform * terms["deform"])
        if "yaw_logits" in out:
            valid = batch["yaw_valid"]
            per_sample = yaw_loss(out["yaw_logits"], batch["yaw"], valid, c.yaw_sigma_bins)
            terms["yaw"] = per_sample.sum() / valid.sum().clamp_min(1)
            total = total + c.w_yaw * terms["yaw"]
        if active:
            total = total + c.w_epipolar * self.epipolar_scale * terms["epipolar"]
        terms["total"] = total
        return terms

    def epipolar(self, out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Mean epipolar residual (pixels) over the front<->front (and back<->back) map pairs."""
        F = batch_fundamental(batch)
        pix_l = crop_to_image(batch["left_uv"], batch["crop_left"], self.crop_size)
        pix_r = crop_to_image(batch["right_uv"], batch["crop_right"], self.crop_size)
        total = 0.0
        for surface in self.surfaces:
            total = total + epipolar_loss(out[f"left_{surface}"], out[f"right_{surface}"], pix_l, pix_r, F,
                                          self.config.epipolar_temperature).mean()
        return total / len(self.surfaces)
