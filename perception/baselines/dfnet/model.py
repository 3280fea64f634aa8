"""DFNet-style depth completion (TransCG): a dense-block U-Net on RGB + raw depth.

    net = DFNet(DFNetModelConfig())
    depth = net(rgb, raw)        # (B, 3, H, W) normalised RGB, (B, 1, H, W) metres (0 = missing)
                                 # -> (B, 1, H, W) completed depth (m)

The raw depth enters clipped to [depth_min, depth_max] and normalised to [0, 1], missing
readings as 0 (the near end of the range, as TransCG's clipped zeros), and is re-injected at every scale of the encoder and
the decoder (nearest-pixel downsampling, so holes and edges are never averaged) and into the
full-resolution head, which also sees the RGB. Any H, W works: the input is padded (edge
replication for RGB, "missing" for depth) to a multiple of stem_stride * 2^(scales - 1) and the
output cropped back.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from perception.baselines.dfnet.config import DFNetModelConfig
from perception.stereopose.backbone import conv_bn_relu


class DenseBlock(nn.Module):
    """`layers` x (BN, ReLU, 3x3 conv adding `growth` channels), each seeing all before it,
    then a 1x1 transition (conv, BN, ReLU) of the concatenation to `c_out` channels."""

    def __init__(self, c_in: int, growth: int, layers: int, c_out: int):
        super().__init__()
        self.layers = nn.ModuleList(
            nn.Sequential(nn.BatchNorm2d(c_in + i * growth), nn.ReLU(),
                          nn.Conv2d(c_in + i * growth, growth, 3, padding=1, bias=False))
            for i in range(layers))
        self.transition = conv_bn_relu(c_in + layers * growth, c_out, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        features = [x]
        for layer in self.layers:
            features.append(layer(torch.cat(features, dim=1)))
        return self.transition(torch.cat(features, dim=1))


def normalise_depth(depth: torch.Tensor, depth_min: float, depth_max: float) -> torch.Tensor:
    """Metres -> [0, 1] over the clip range; missing (<= 0 or non-finite) -> 0."""
    valid = torch.isfinite(depth) & (depth > 0)
    scaled = (torch.nan_to_num(depth).clamp(depth_min, depth_max) - depth_min) / (depth_max - depth_min)
    return torch.where(valid, scaled, torch.zeros_like(depth))


class DFNet(nn.Module):
    """Dense-block U-Net with depth re-injection; see the module docstring."""

    def __init__(self, config: DFNetModelConfig):
        super().__init__()
        if len(config.channels) < 2 or not 0 < config.depth_min < config.depth_max or config.stem_stride not in (1, 2):
            raise ValueError(f"bad DFNet config {config}")
        self.config = config
        c = config.channels
        self.stem = conv_bn_relu(4, c[0], 3, stride=config.stem_stride)
        self.encoder = nn.ModuleList(
            DenseBlock((c[0] if i == 0 else c[i - 1]) + 1, config.growth, config.layers, c[i]) for i in range(len(c)))
        self.decoder = nn.ModuleList(
            DenseBlock(c[i + 1] + c[i] + 1, config.growth, config.layers, c[i]) for i in range(len(c) - 1))
        self.head = nn.Sequential(conv_bn_relu(c[0] + 4, c[0] // 2, 3), nn.Conv2d(c[0] // 2, 1, 1))

    @property
    def multiple(self) -> int:
        """Internal sizes are padded to multiples of this."""
        return self.config.stem_stride * 2 ** (len(self.config.channels) - 1)

    def forward(self, rgb: torch.Tensor, raw_depth: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) normalised RGB, (B, 1, H, W) raw depth (m) -> (B, 1, H, W) depth (m)."""
        if rgb.ndim != 4 or rgb.shape[1] != 3 or raw_depth.shape != (rgb.shape[0], 1, *rgb.shape[2:]):
            raise ValueError(f"rgb must be (B, 3, H, W) and raw_depth (B, 1, H, W), got {tuple(rgb.shape)}, "
                             f"{tuple(raw_depth.shape)}")
        cfg = self.config
        h, w = rgb.shape[2:]
        pad_h, pad_w = -h % self.multiple, -w % self.multiple
        d = normalise_depth(raw_depth, cfg.depth_min, cfg.depth_max)
        if pad_h or pad_w:
            rgb = F.pad(rgb, (0, pad_w, 0, pad_h), mode="replicate")
            d = F.pad(d, (0, pad_w, 0, pad_h), value=0.0)
        s = cfg.stem_stride
        depths = [d[..., ::s * 2 ** i, ::s * 2 ** i] for i in range(len(cfg.channels))]   # nearest pyramid
        x = self.stem(torch.cat([rgb, d], dim=1))
        skips = []
        for i, block in enumerate(self.encoder):
            if i > 0:
                x = F.max_pool2d(x, 2)
            x = block(torch.cat([x, depths[i]], dim=1))
            skips.append(x)
        for i in reversed(range(len(self.decoder))):
            x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
            x = self.decoder[i](torch.cat([x, skips[i], depths[i]], dim=1))
        if s > 1:
            x = F.interpolate(x, scale_factor=float(s), mode="bilinear", align_corners=False)
        out = self.head(torch.cat([x, rgb, d], dim=1))[..., :h, :w]
        return cfg.depth_min + (cfg.depth_max - cfg.depth_min) * out

    def complete(self, rgb: torch.Tensor, raw_depth: torch.Tensor) -> torch.Tensor:
        """forward() clamped to the clip range (inference)."""
        return self(rgb, raw_depth).clamp(self.config.depth_min, self.config.depth_max)
