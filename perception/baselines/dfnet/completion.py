"""Inference with a trained DFNet: full-resolution RGB + raw depth -> completed depth.

    completer = DepthCompleter()                       # assets/checkpoints/dfnet
    depth = completer.complete(obs.left_rgb, obs.depth)   # (H, W) float32 metres

Frames are brought to the network's training resolution the way the training frames were made
(`depth_frames.downsample_frame`: RGB by area, raw depth by nearest pixel) when the image is an
integer multiple of it, completed, and returned at the input resolution by nearest-pixel
upsampling (each network pixel covers a factor x factor block). Other sizes run as they are.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch

from perception.training.checkpoint import CHECKPOINT_ROOT, load_checkpoint, read_train_info
from perception.baselines.dfnet.frames import downsample_nearest
from perception.baselines.dfnet.model import DFNet
from perception.baselines.dfnet.config import DFNetConfig
from perception.training.device import resolve_device
from perception.stereopose.preprocess import normalize_rgb

DFNET_CHECKPOINT = CHECKPOINT_ROOT / "dfnet"
MAKE_DFNET = ("python -m perception.baselines.dfnet.datagen --split train --scenes 2000 --out data/depth_train "
              "--workers 2 && python -m perception.baselines.dfnet.train --config cpu --data data/depth_train "
              "--out assets/checkpoints/dfnet")


def network_factor(width: int, height: int, net_width: int, net_height: int) -> int:
    """Integer downsampling factor from (width, height) to the network's size, 1 if none fits."""
    factor = width // net_width
    if factor >= 1 and width == factor * net_width and height == factor * net_height:
        return factor
    return 1


class DepthCompleter:
    """A DFNet checkpoint ready for inference; see the module docstring."""

    def __init__(self, checkpoint: str | Path = DFNET_CHECKPOINT, device: str = "auto",
                 network_size: tuple[int, int] | None = None):
        self.device = resolve_device(device)
        self.model, self.config = load_checkpoint(checkpoint, DFNetConfig, lambda c: DFNet(c.model), MAKE_DFNET,
                                                  self.device)
        self.checkpoint = Path(checkpoint)
        data = read_train_info(checkpoint).get("data") or {}
        self.network_size = network_size or (int(data.get("width", 320)), int(data.get("height", 240)))
        """(W, H) the network was trained at: the training frames' size from train.json (320 x 240)."""

    @torch.no_grad()
    def complete_small(self, rgb: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """(h, w, 3) uint8 and (h, w) metres at the network's resolution -> (h, w) float32 metres."""
        d = self.config.data
        x = torch.from_numpy(normalize_rgb(rgb.astype(np.float32) / 255.0, d.rgb_mean, d.rgb_std))[None]
        depth = torch.from_numpy(np.ascontiguousarray(raw, np.float32))[None, None]
        out = self.model.complete(x.to(self.device), depth.to(self.device))
        return out[0, 0].cpu().numpy().astype(np.float32)

    def complete(self, rgb: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB and (H, W) raw depth (m, 0 = missing) -> (H, W) completed depth (m)."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or raw.shape != rgb.shape[:2]:
            raise ValueError(f"rgb must be (H, W, 3) and raw (H, W), got {rgb.shape}, {raw.shape}")
        h, w = raw.shape
        f = network_factor(w, h, *self.network_size)
        if f == 1:
            return self.complete_small(rgb, raw)
        small = self.complete_small(cv2.resize(rgb, (w // f, h // f), interpolation=cv2.INTER_AREA),
                                    downsample_nearest(raw, h // f, w // f))
        return np.repeat(np.repeat(small, f, axis=0), f, axis=1)
