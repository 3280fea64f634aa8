"""The segmenter's loss: class cross-entropy plus a weighted boundary binary cross-entropy.

    terms = segmenter_loss(net(batch["rgb"]), batch, SegmenterLossConfig())   # {'total', 'classes', 'boundary', 'glass_iou'}
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from perception.segmentation.config import SegmenterLossConfig


def glass_iou(class_logits: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
    """IoU of predicted glass (p(background) < 0.5) against true glass pixels over the batch
    (1 when both are empty)."""
    pred, true = torch.softmax(class_logits, 1)[:, 0] < 0.5, classes > 0
    union = (pred | true).sum()
    return (pred & true).sum() / union if union > 0 else torch.ones((), device=classes.device)


def segmenter_loss(out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor],
                   config: SegmenterLossConfig) -> dict[str, torch.Tensor]:
    """Loss terms of one batch: out from SegmenterNet, batch with 'classes' (B, H, W) int64 and
    'boundary' (B, H, W) float; 'glass_iou' is a figure, not optimised."""
    ce = F.cross_entropy(out["classes"], batch["classes"])
    pos_weight = torch.tensor(config.boundary_pos_weight, device=ce.device)
    bce = F.binary_cross_entropy_with_logits(out["boundary"][:, 0], batch["boundary"], pos_weight=pos_weight)
    total = config.w_class * ce + config.w_boundary * bce
    return {"total": total, "classes": ce.detach(), "boundary": bce.detach(),
            "glass_iou": glass_iou(out["classes"].detach(), batch["classes"])}
