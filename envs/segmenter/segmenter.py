"""The trained segmenter: RGB views -> instances, and a stereo pair -> slots in the env's format.

    seg = Segmenter.load("assets/checkpoints/segmenter")
    view = seg.segment(rgb)                                   # ViewInstances at rgb's resolution
    stereo = seg.segment_stereo(left_rgb, right_rgb, K, baseline)
    stereo.instance_mask, stereo.instance_mask_right          # (H, W) uint8, 0 none, slot i = pair i - 1
    stereo.category, stereo.scores                            # (max_objects,) int64 (−1 empty), (n_slots,)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch

from envs.segmenter.association import associate
from envs.segmenter.checkpoint import load_segmenter_net
from envs.segmenter.config import InstanceConfig, SegmenterInput
from envs.segmenter.instances import ViewInstances, extract_instances
from envs.segmenter.model import SegmenterNet

DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / "segmenter"


@dataclass
class StereoSegmentation:
    """One stereo pair's associated instances as the env's detection input."""

    instance_mask: np.ndarray
    """(H, W) uint8 left mask: slot i + 1 = pair i."""
    instance_mask_right: np.ndarray
    """(H, W) uint8 right mask, the same slots."""
    category: np.ndarray
    """(max_objects,) int64: category id of slot i at index i - 1, −1 = empty."""
    scores: np.ndarray
    """(n_slots,) float64: the mean of the two views' instance scores."""
    left: ViewInstances
    right: ViewInstances
    pairs: list[tuple[int, int]] = field(default_factory=list)
    """(left index, right index) of each slot, in slot order."""


def paint(masks: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """(H, W) uint8 with mask k painted as k + 1 (later masks do not overwrite earlier ones)."""
    out = np.zeros(shape, np.uint8)
    for k, m in enumerate(masks):
        out[m & (out == 0)] = k + 1
    return out


class Segmenter:
    """A SegmenterNet with its inference settings and the instance / association settings."""

    def __init__(self, net: SegmenterNet, config: SegmenterInput, instances: InstanceConfig | None = None,
                 device: str | torch.device = "cpu"):
        self.net, self.config = net.to(device).eval(), config
        self.instances = instances or InstanceConfig()
        self.device = torch.device(device)

    @classmethod
    def load(cls, directory: str | Path = DEFAULT_CHECKPOINT, instances: InstanceConfig | None = None,
             device: str | torch.device = "cpu") -> "Segmenter":
        """The checkpoint of `directory`; CheckpointError naming how to make it when it is missing,
        corrupt or does not fit its config.json."""
        net, config = load_segmenter_net(directory)
        return cls(net, config, instances, device)

    def network_input(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 -> (3, h, w) float32 at the network resolution (area resize), normalised."""
        m = self.config.model
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) RGB image, got shape {rgb.shape}")
        small = rgb if rgb.shape[:2] == (m.input_height, m.input_width) else \
            cv2.resize(rgb, (m.input_width, m.input_height), interpolation=cv2.INTER_AREA)
        scaled = (small.astype(np.float32) / 255.0 - np.asarray(self.config.rgb_mean, np.float32)) \
            / np.asarray(self.config.rgb_std, np.float32)
        return np.ascontiguousarray(scaled.transpose(2, 0, 1))

    @torch.no_grad()
    def maps(self, rgbs: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(class_prob (C, h, w), boundary_prob (h, w)) of each view], one network batch."""
        x = torch.from_numpy(np.stack([self.network_input(r) for r in rgbs])).to(self.device)
        out = self.net(x)
        cls = torch.softmax(out["classes"], 1).cpu().numpy()
        bnd = torch.sigmoid(out["boundary"][:, 0]).cpu().numpy()
        return list(zip(cls, bnd))

    def segment(self, rgb: np.ndarray) -> ViewInstances:
        """The instances of one (H, W, 3) uint8 view, masks at (H, W)."""
        (c, b), = self.maps([rgb])
        return extract_instances(c, b, self.instances, (rgb.shape[1], rgb.shape[0]))

    def segment_stereo(self, left_rgb: np.ndarray, right_rgb: np.ndarray, K: np.ndarray, baseline: float,
                       max_objects: int = 6) -> StereoSegmentation:
        """Both views' instances and their association into at most `max_objects` slots (the
        highest-scoring pairs; slots in left-instance order)."""
        if left_rgb.shape != right_rgb.shape:
            raise ValueError(f"left and right views differ in shape: {left_rgb.shape} vs {right_rgb.shape}")
        size = (left_rgb.shape[1], left_rgb.shape[0])
        (cl, bl), (cr, br) = self.maps([left_rgb, right_rgb])
        left = extract_instances(cl, bl, self.instances, size)
        right = extract_instances(cr, br, self.instances, size)
        fx = float(np.asarray(K)[0, 0]) * self.config.model.input_width / size[0]
        pairs = associate(left, right, fx, float(np.ravel(baseline)[0]), self.instances)
        scores = np.array([(left.scores[i] + right.scores[j]) / 2 for i, j in pairs], np.float64)
        if len(pairs) > max_objects:
            keep = sorted(np.argsort(-scores, kind="stable")[:max_objects])
            pairs, scores = [pairs[k] for k in keep], scores[keep]
        category = np.full(max_objects, -1, np.int64)
        for slot, (i, j) in enumerate(pairs):
            category[slot] = int(np.argmax(left.category_probs[i] + right.category_probs[j]))
        shape = left_rgb.shape[:2]
        return StereoSegmentation(instance_mask=paint([left.masks[i] for i, _ in pairs], shape),
                                  instance_mask_right=paint([right.masks[j] for _, j in pairs], shape),
                                  category=category, scores=scores, left=left, right=right, pairs=pairs)
