"""The segmenter network: a small U-Net giving per-pixel class and boundary logits.

    net = SegmenterNet(SegmenterModelConfig())
    out = net(rgb)          # rgb (B, 3, H, W) normalised, H and W multiples of 16
    out["classes"]          # (B, C, H, W) logits: background, bottle, cup, mug
    out["boundary"]         # (B, 1, H, W) logits: instance-boundary pixels
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from envs.segmenter.config import SegmenterModelConfig


def conv_bn(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class SegmenterNet(nn.Module):
    """Encoder at strides 2..16 (two 3x3 convs per scale), a decoder back to stride 2 with skip
    connections, 1x1 heads and a bilinear upsampling to the input resolution."""

    STRIDE = 16
    """Input sides must be multiples of this."""

    def __init__(self, config: SegmenterModelConfig):
        super().__init__()
        ch = config.channels
        self.encoder = nn.ModuleList()
        cin = 3
        for c in ch:
            self.encoder.append(nn.Sequential(conv_bn(cin, c, 2), conv_bn(c, c)))
            cin = c
        self.decoder = nn.ModuleList(conv_bn(ch[i + 1] + ch[i], ch[i]) for i in reversed(range(len(ch) - 1)))
        self.head = nn.Sequential(conv_bn(ch[0], ch[0]), nn.Conv2d(ch[0], config.classes + 1, 1))

    def forward(self, rgb: torch.Tensor) -> dict[str, torch.Tensor]:
        h, w = rgb.shape[-2:]
        if h % self.STRIDE or w % self.STRIDE:
            raise ValueError(f"input sides must be multiples of {self.STRIDE}, got {w}x{h}")
        skips, x = [], rgb
        for block in self.encoder:
            x = block(x)
            skips.append(x)
        x = skips.pop()
        for block in self.decoder:
            skip = skips.pop()
            x = block(torch.cat([F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False), skip], 1))
        logits = F.interpolate(self.head(x), size=(h, w), mode="bilinear", align_corners=False)
        return {"classes": logits[:, :-1], "boundary": logits[:, -1:]}
